"""Point clouds from and to PLY (ASCII/binary, via trimesh), PCD (ASCII/binary) and XYZ text.

Units: the file's coordinates times ``scale`` (1 for metres, 1e-3 for millimetres).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from planning.registration.errors import RegistrationError

__all__ = ["SCAN_SUFFIXES", "read_scan", "write_scan"]

SCAN_SUFFIXES = (".ply", ".pcd", ".xyz", ".txt", ".csv")

_PCD_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 4): "<i4", ("U", 4): "<u4",
              ("I", 2): "<i2", ("U", 2): "<u2", ("I", 1): "i1", ("U", 1): "u1"}  # fmt: skip


def _read_pcd(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise RegistrationError(f"{path.name}: PCD header has no DATA line")
        line = raw[pos:end].decode("ascii", "replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        header[key.upper()] = vals
        if key.upper() == "DATA":
            break
    fields = header.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise RegistrationError(f"{path.name}: PCD FIELDS {fields} lack x, y, z")
    n = int(header.get("POINTS", header.get("WIDTH", ["0"]))[0])
    mode = header["DATA"][0].lower()
    cols = [fields.index(c) for c in ("x", "y", "z")]
    if mode == "ascii":
        data = np.loadtxt(raw[pos:].decode("ascii").splitlines(), ndmin=2)
        return data[:, cols].astype(np.float64)
    if mode != "binary":
        raise RegistrationError(
            f"{path.name}: PCD DATA {mode!r} is not supported (ascii or binary; "
            "re-save binary_compressed clouds as binary)"
        )
    sizes = [int(s) for s in header.get("SIZE", [])]
    types = header.get("TYPE", [])
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    try:
        dtype = np.dtype(
            [
                (f, _PCD_TYPES[(t, s)], (c,))
                for f, t, s, c in zip(fields, types, sizes, counts, strict=True)
            ]
        )
    except (KeyError, ValueError) as exc:
        raise RegistrationError(f"{path.name}: PCD SIZE/TYPE/COUNT not understood") from exc
    rec = np.frombuffer(raw, dtype=dtype, count=n, offset=pos)
    return np.column_stack([rec[c][:, 0] for c in ("x", "y", "z")]).astype(np.float64)


def read_scan(path: str | Path, scale: float = 1.0) -> np.ndarray:
    """(n, 3) float64 points of a scan file, times ``scale`` (to metres).

    Parameters
    ----------
    path : .ply (points or the vertices of a mesh), .pcd, or .xyz/.txt/.csv (x y z per line,
        separated by spaces or commas; further columns ignored; '#' comments).
    scale : file unit in metres (1e-3 for mm).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if not p.is_file():
        raise RegistrationError(f"scan file {p} does not exist")
    try:
        if suffix == ".ply":
            geom = trimesh.load(p, file_type="ply", process=False)
            if not isinstance(geom, trimesh.PointCloud | trimesh.Trimesh):
                raise RegistrationError(f"scan {p.name}: the PLY holds no single point set")
            pts = np.asarray(geom.vertices, dtype=np.float64)
        elif suffix == ".pcd":
            pts = _read_pcd(p)
        elif suffix in (".xyz", ".txt", ".csv"):
            text = p.read_text().replace(",", " ")
            rows = [
                ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")
            ]
            if rows and not rows[0].split()[0].lstrip("+-").replace(".", "", 1).isdigit():
                rows = rows[1:]  # header line (x y z ...)
            pts = np.loadtxt(rows, ndmin=2)[:, :3].astype(np.float64)
        else:
            raise RegistrationError(
                f"scan {p.name}: unknown suffix {suffix!r}; allowed {', '.join(SCAN_SUFFIXES)}"
            )
    except RegistrationError:
        raise
    except (OSError, ValueError, IndexError) as exc:
        raise RegistrationError(f"scan {p.name}: cannot read it ({exc})") from exc
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise RegistrationError(f"scan {p.name}: no (x, y, z) points found")
    return pts * float(scale)


def write_scan(path: str | Path, points: np.ndarray) -> None:
    """Write (n, 3) points (m) as .ply (binary), .pcd (binary) or .xyz (text)."""
    p = Path(path)
    pts = np.asarray(points, dtype=np.float64)
    suffix = p.suffix.lower()
    if suffix == ".ply":
        p.write_bytes(trimesh.PointCloud(pts).export(file_type="ply"))
    elif suffix == ".pcd":
        head = (
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\n"
            f"WIDTH {len(pts)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(pts)}\nDATA binary\n"
        )
        p.write_bytes(head.encode("ascii") + pts.astype("<f8").tobytes())
    elif suffix in (".xyz", ".txt"):
        np.savetxt(p, pts, fmt="%.9g")
    else:
        raise RegistrationError(f"scan {p.name}: write .ply, .pcd or .xyz, not {suffix!r}")
