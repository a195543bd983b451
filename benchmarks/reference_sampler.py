"""The triangle sampler missionctl used before issue 10, kept as the import benchmark's reference.

It divides every edge of a triangle by its *longest* edge and samples the whole barycentric grid,
so a triangle gets about ``(longest / spacing)**2 / 2`` points whatever its area: a 100 m strip
10 cm wide gets 320,000 points at a spacing of 12.5 cm. ``benchmarks/planning.py`` runs it in a
child process next to today's sampler (``missionctl.maps.sampling.voxelize_triangles``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def sample_triangles(
    vertices: npt.NDArray[np.float64], triangles: npt.NDArray[np.int64], spacing_m: float
) -> npt.NDArray[np.float64]:
    """Points on every triangle, no farther than ``spacing_m`` apart along its edges."""
    if len(triangles) == 0:
        return np.zeros((0, 3))
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    longest = np.max(
        np.stack(
            [
                np.linalg.norm(b - a, axis=1),
                np.linalg.norm(c - b, axis=1),
                np.linalg.norm(a - c, axis=1),
            ]
        ),
        axis=0,
    )
    divisions = np.maximum(1, np.ceil(longest / spacing_m)).astype(np.int64)
    out = []
    for n in np.unique(divisions):
        pick = divisions == n
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u = (i[keep] / n)[None, :, None]
        v = (j[keep] / n)[None, :, None]
        pa, pb, pc = a[pick][:, None, :], b[pick][:, None, :], c[pick][:, None, :]
        out.append((pa + u * (pb - pa) + v * (pc - pa)).reshape(-1, 3))
    return np.concatenate(out)
