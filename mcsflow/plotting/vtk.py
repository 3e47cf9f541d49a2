"""ParaView output of the snapshots (optional extra: pyvista, imported lazily).

Per snapshot ``<P>``: ``discs_<P>.vtp`` (one vertex per disc centre; point data ``radius``
[m], ``velocity`` [m/s], ``omega`` [rad/s], ``clump``) and ``contacts_<P>.vtp`` (one line per
loaded contact as drawn in the force-chain maps; cell data ``force`` [N per m], ``bonded``).
``snapshots.pvd`` collects them as a time series (timestep = simulated time [s]; part 0 discs,
part 1 contacts). In ParaView: open the .pvd, apply "Point Gaussian" with scale array
``radius`` to the discs, colour contacts by ``force``.
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import xarray as xr

from mcsflow.analysis.force_chains import force_segments
from mcsflow.errors import NotBuiltError


def _pyvista():  # type: ignore[no-untyped-def]
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        import pyvista
    except ImportError:
        raise NotBuiltError(
            "--vtk needs the optional extra pyvista (pip install 'mcsflow[vtk]'); skipped"
        ) from None
    pyvista.OFF_SCREEN = True
    return pyvista


def have_pyvista() -> bool:
    """True if pyvista can be imported."""
    try:
        _pyvista()
    except NotBuiltError:
        return False
    return True


def write_snapshot_vtp(snapshot: xr.Dataset, out_dir: Path, name: str) -> tuple[Path, Path]:
    """Write ``discs_<name>.vtp`` and ``contacts_<name>.vtp``; returns both paths."""
    pv = _pyvista()
    x, y = snapshot["x"].values, snapshot["y"].values
    pts = np.column_stack([x, y, np.zeros_like(x)]).astype(np.float64)
    discs = pv.PolyData(pts)
    discs.point_data["radius"] = np.asarray(snapshot["r"].values, dtype=np.float64)
    vel = np.column_stack([snapshot["vx"].values, snapshot["vy"].values, np.zeros_like(x)])
    discs.point_data["velocity"] = vel.astype(np.float64)
    discs.point_data["omega"] = np.asarray(snapshot["omega"].values, dtype=np.float64)
    discs.point_data["clump"] = np.asarray(snapshot["clump"].values, dtype=np.int64)
    seg = force_segments(snapshot, name)
    n = seg.force.size
    cpts = np.zeros((2 * n, 3))
    cpts[0::2, :2] = seg.start
    cpts[1::2, :2] = seg.end
    lines = np.column_stack([np.full(n, 2), 2 * np.arange(n), 2 * np.arange(n) + 1]).ravel()
    contacts = pv.PolyData(cpts, lines=lines) if n else pv.PolyData()
    if n:
        contacts.cell_data["force"] = seg.force
        contacts.cell_data["bonded"] = seg.bonded.astype(np.int8)
    out_dir.mkdir(parents=True, exist_ok=True)
    pd, pc = out_dir / f"discs_{name}.vtp", out_dir / f"contacts_{name}.vtp"
    discs.save(str(pd))
    contacts.save(str(pc))
    return pd, pc


def write_pvd(snapshots: dict[str, xr.Dataset], out_dir: str | Path) -> Path:
    """Write every snapshot as .vtp files plus ``snapshots.pvd`` (time order); returns it."""
    out = Path(out_dir)
    ordered = sorted(snapshots.items(), key=lambda kv: float(kv[1].attrs.get("time", 0.0)))
    rows = []
    for name, ds in ordered:
        pd, pc = write_snapshot_vtp(ds, out, name)
        t = float(ds.attrs.get("time", 0.0))
        for part, f in ((0, pd), (1, pc)):
            rows.append(
                f'    <DataSet timestep="{t!r}" group="" part="{part}" '
                f"name={quoteattr(name)} file={quoteattr(f.name)}/>"
            )
    text = (
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        + "\n".join(rows)
        + "\n  </Collection>\n</VTKFile>\n"
    )
    pvd = out / "snapshots.pvd"
    pvd.write_text(text, "utf-8")
    return pvd
