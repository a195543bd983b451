"""Lazy imports of heavy optional-at-import-time libraries, with errors that say what to install.

open3d is a hard dependency, but it is imported only where meshes and point clouds are read, so
that ``missionctl --help`` stays fast. On Debian it also needs the system library libusb-1.0;
without it the import fails with an obscure ``OSError``, which we turn into an instruction.
"""

from __future__ import annotations

from types import ModuleType

from missionctl.errors import DependencyError

__all__ = ["DependencyError", "require_open3d"]


def require_open3d() -> ModuleType:
    """Import and return ``open3d``, or raise :class:`DependencyError` naming the fix."""
    try:
        import open3d
    except OSError as exc:
        if "libusb" in str(exc):
            raise DependencyError(
                "open3d cannot load the system library libusb-1.0: install the Debian package "
                "libusb-1.0-0 (bash .ci/setup-debian.sh does it)"
            ) from None
        raise DependencyError(f"open3d cannot be loaded: {exc}") from None
    except ImportError as exc:
        raise DependencyError(
            f"open3d is not installed ({exc}); install missionctl with pip, which installs "
            "open3d-cpu on Linux x86_64"
        ) from None
    return open3d
