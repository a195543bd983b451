"""open3d must really load where the tests run: CI installs libusb, so nothing may skip it."""

from __future__ import annotations

import builtins
from typing import Any

import pytest

from missionctl.deps import DependencyError, require_open3d


def test_open3d_loads() -> None:
    o3d = require_open3d()
    mesh = o3d.geometry.TriangleMesh.create_box(1.0, 1.0, 1.0)
    assert len(mesh.triangles) == 12


def test_missing_libusb_is_explained(monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def fake_import(name: str, *args: Any, **kwargs: Any) -> Any:
        if name == "open3d":
            raise OSError("libusb-1.0.so.0: cannot open shared object file: No such file")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(__import__("sys").modules, "open3d", raising=False)
    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(DependencyError) as info:
        require_open3d()
    assert str(info.value) == (
        "open3d cannot load the system library libusb-1.0: install the Debian package "
        "libusb-1.0-0 (bash .ci/setup-debian.sh does it)"
    )
