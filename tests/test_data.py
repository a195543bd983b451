"""The suite passes from a plain clone: its real maps are in tests/data, with their licences.

A clone has no ``shared`` folder beside it, so no test, benchmark or example may refer to one.
The conftest's audit hook refuses any read under it at run time; this file checks that the hook
works and that nothing in the repository's code even names such a path.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.conftest import DATA, OUTSIDE_SHARED, ROOT

#: What a reference to the old location looks like in code: "../shared", or a path built
#: from the repository's parent and "shared" (``ROOT.parent / "shared"``).
_SHARED_REFERENCE = re.compile(r"\.\./shared\b|parent\s*/\s*[\"']shared[\"']")


def test_every_data_folder_has_its_licence() -> None:
    licences = {
        "cave_ltu": "LICENSE",
        "mine_gm_kum": "LICENSE.md",
        "octomap": "LICENSE_octomap.txt",
    }
    folders = sorted(p.name for p in DATA.iterdir() if p.is_dir())
    assert folders == sorted(licences)
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    for folder, licence in licences.items():
        assert (DATA / folder / licence).is_file(), folder
        assert f"`{folder}/" in readme, folder
    assert "CC-BY-4.0" in readme and "PERSEPHONE project (EU Horizon Europe grant 101138451)" in (
        DATA / "mine_gm_kum" / "LICENSE.md"
    ).read_text(encoding="utf-8")


def test_the_files_the_tests_read_are_committed_not_ignored() -> None:
    import subprocess

    files = [p for p in DATA.rglob("*") if p.is_file()]
    assert len(files) > 60
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", *(str(p) for p in files)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert ignored == []


def test_reading_the_outside_shared_folder_fails() -> None:
    for target in (OUTSIDE_SHARED / "data" / "README.md", OUTSIDE_SHARED):
        with pytest.raises(
            PermissionError, match=r"tests must not read .*: the suite must pass on"
        ):
            if target.suffix:
                target.open("rb")
            else:
                list(target.iterdir())


@pytest.mark.parametrize("folder", ["tests", "benchmarks", "missionctl", "examples", ".ci"])
def test_no_code_refers_to_a_shared_folder_beside_the_repository(folder: str) -> None:
    # The guard itself (the conftest's hook and this test) names the folder it refuses.
    guards = {Path(__file__).resolve(), ROOT / "tests" / "conftest.py"}
    offenders = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in sorted((ROOT / folder).rglob("*"))
        if path.is_file()
        and path.suffix in {".py", ".yaml", ".yml", ".md", ""}
        and path not in guards
        for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
        if _SHARED_REFERENCE.search(line)
    ]
    assert offenders == []
