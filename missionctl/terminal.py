"""Text for terminals and CI logs: names and paths come from users, and may carry control codes.

A mission named ``"\\x1b]0;pwned\\x07"`` would set the terminal's title, ``"\\x1b[2J"`` clear the
screen, and a right-to-left override (U+202E) reverse what follows it. Everything missionctl
prints for people goes through :func:`printable`, which spells such characters out instead
(``\\x1b``, ``\\u202e``). GitHub Actions reads ``::error file=...::message`` lines from a log:
:func:`github_data` and :func:`github_property` escape what its rules say, so that a crafted file
name cannot end the annotation and start another.

A leaf module: it imports nothing of missionctl.
"""

from __future__ import annotations

import re

__all__ = ["github_data", "github_property", "printable"]

# C0 and C1 controls and DEL, the bidirectional controls, the line and paragraph separators
# (which some terminals and editors take for new lines), and lone UTF-16 surrogates: a file
# name of bytes that are not UTF-8 reaches Python as "\udc80", which no UTF-8 stream, font or
# JSON reader takes.
_OTHERS = "\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069\ud800-\udfff"
_UNSAFE = re.compile(f"[\x00-\x1f{_OTHERS}]")
_UNSAFE_BUT_NEWLINE = re.compile(f"[\x00-\x09\x0b-\x1f{_OTHERS}]")


def _spell(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: str, *, newlines: bool = True) -> str:
    """``text`` with every control character spelled out (``\\x1b``, ``\\u202e``).

    ``newlines`` keeps ``\\n`` (a message of several lines); without it a newline is spelled
    out too (one name, one line).
    """
    return (_UNSAFE_BUT_NEWLINE if newlines else _UNSAFE).sub(_spell, text)


def github_data(text: str) -> str:
    """The message of a workflow command (after ``::``): ``%``, CR and LF escaped, as GitHub's
    toolkit does, and other control characters spelled out."""
    escaped = text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    return printable(escaped)


def github_property(text: str) -> str:
    """A property value of a workflow command (``file=...``): as :func:`github_data`, and ``:``
    and ``,`` too, which would end the property."""
    return github_data(text).replace(":", "%3A").replace(",", "%2C")
