"""The console's files: where serve looks for them, what they load, and that the wheel has them."""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

from missionctl.console import STATIC_DIR
from missionctl.service.server import console_dir
from tests.conftest import ROOT


def test_serve_serves_the_console_folder() -> None:
    assert console_dir() == STATIC_DIR
    assert (STATIC_DIR / "index.html").is_file()


def test_the_page_loads_nothing_from_elsewhere() -> None:
    """No CDN, no network at run time: every URL in the page's files is relative."""
    files = [p for p in STATIC_DIR.rglob("*") if p.is_file()]
    assert {p.suffix for p in files} <= {".html", ".css", ".js"}
    found = 0
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert not re.search(
            r"(?i)\b(?:https?:)?//[a-z0-9.-]+\.[a-z]{2,}",
            text.replace("http://www.w3.org/2000/svg", ""),
        ), path
        for ref in re.findall(r"""(?:src|href)=["']([^"']+)["']""", text):
            assert (
                ref.startswith("data:")
                or (STATIC_DIR / path.parent.relative_to(STATIC_DIR) / ref).resolve().is_file()
            ), (path, ref)
        imports = re.findall(r"""from\s+["'](\.[^"']+)["']""", text)
        found += len(imports)
        for ref in imports:
            assert (path.parent / ref).resolve().is_file(), (path, ref)
    assert found >= 10  # the pattern does find the modules' imports


def test_the_wheel_ships_the_console(tmp_path: Path) -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    (wheel,) = tmp_path.glob("missionctl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {
        "missionctl/console/static/" + str(p.relative_to(STATIC_DIR))
        for p in STATIC_DIR.rglob("*")
        if p.is_file()
    }
    assert expected and expected <= names, sorted(expected - names)
