"""The operator console: one web page served by ``missionctl serve`` at ``/``.

Static files only (``static/``: HTML, CSS and plain JavaScript modules, no build step, no
third-party code, nothing loaded from the network), shipped in the wheel. The page reads the
operator API of :mod:`missionctl.service` and follows the mission on its live event stream;
``docs/operator.md`` describes it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["STATIC_DIR"]

#: The folder served at ``/`` (``missionctl.service.server.console_dir`` names the same one:
#: the service sits under the console in the layers and cannot import it).
STATIC_DIR = Path(__file__).resolve().parent / "static"
