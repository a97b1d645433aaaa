"""MERL ``.binary`` isotropic BRDFs (Matusik et al. 2003), tabulated onto the UTIA grid.

The MERL database (cited as [MPBM03a] in Filip & Vavra 2014, Section 2) stores an isotropic BRDF
in Rusinkiewicz's half/difference-angle parameterisation:

* a header of three little-endian int32 dimensions, ``90, 90, 180``;
* ``3 * 90 * 90 * 180`` little-endian float64 values, C order ``[channel][theta_h][theta_d][phi_d]``
  (``phi_d`` fastest, red block first);
* physical values are the stored ones times the channel scales ``1/1500``, ``1.15/1500`` and
  ``1.66/1500`` (red, green, blue); negative stored values mark missing measurements.

Bin coordinates (the MERL reference reader's mapping, angles in degrees):
``u_h = sqrt(90 * theta_h)`` (the square-root mapping that packs bins near the highlight),
``u_d = theta_d`` and ``u_p = phi_d`` with ``phi_d`` folded into ``[0, 180)`` by the reciprocity
symmetry ``B(phi_d) = B(phi_d + 180)``. Sample ``k`` of an axis is taken to lie at ``u = k``.

Tabulation onto the 6x48x6x48 UTIA grid (Section 3): each node ``(theta_i, phi_i, theta_v,
phi_v)`` is converted to half/difference angles and looked up, vectorised over all 82,944 nodes.
Two lookups are offered:

``"nearest"``
    The MERL reference reader's rule: truncate each coordinate to its bin (clamped to the table).
    Coordinates within ``1e-9`` below a bin edge count as on the edge, so exact grid angles such as
    ``theta_d = 30`` do not fall into the lower bin through rounding; ``phi_d = 180`` folds onto
    bin 0 (the same direction by the symmetry), where the reference code clamps it into bin 179.
    On a smooth test BRDF it is off by up to 7.5 % at the UTIA nodes (the truncation bias).
``"linear"`` (default)
    Trilinear interpolation between the samples at integer coordinates, periodic in ``phi_d``
    and held constant past the last ``theta`` sample. Missing neighbours are left out and the
    weights of the others renormalised. On the same smooth test BRDF it is within 0.1 %.

A node with no usable value (missing bin, or all eight neighbours missing) becomes 0; their
number is recorded in ``table.metadata["merl_missing_values"]`` and a warning is issued.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats._atomic import write_bytes_atomic
from brdfval.data.formats._sniff import sniff_format
from brdfval.data.grid import N_PHI, N_THETA, PHIS_DEG, THETAS_DEG
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = [
    "MERL_DIMS",
    "MERL_SCALE",
    "MERL_SHAPE",
    "half_diff_angles",
    "merl_coordinates",
    "merl_sample_angles",
    "lookup_merl",
    "read_merl",
    "write_merl",
]

#: Dimensions in the header: theta_h, theta_d, phi_d bins.
MERL_DIMS = (90, 90, 180)
#: Shape of the value array: ``[channel][theta_h][theta_d][phi_d]``.
MERL_SHAPE = (3, *MERL_DIMS)
#: Factors turning stored values into BRDF values (red, green, blue).
MERL_SCALE = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])

_HEADER_BYTES = 12
_N_VALUES = int(np.prod(MERL_SHAPE))
_FILE_BYTES = _HEADER_BYTES + 8 * _N_VALUES
_EDGE_EPS = 1e-9


def _direction(theta: NDArray, phi: NDArray) -> NDArray:
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def half_diff_angles(
    theta_i: ArrayLike, phi_i: ArrayLike, theta_v: ArrayLike, phi_v: ArrayLike
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Rusinkiewicz half/difference angles of direction pairs, all angles in radians.

    The half vector ``h = normalise(i + v)`` gives ``(theta_h, phi_h)``; the difference vector is
    ``i`` rotated by ``-phi_h`` about the normal and then by ``-theta_h`` about the binormal,
    giving ``(theta_d, phi_d)`` with ``phi_d`` in ``(-pi, pi]``. Azimuths follow SPEC
    (``phi = atan2(y, x)`` in the local frame).

    Returns
    -------
    theta_h, phi_h, theta_d, phi_d
        Arrays of the broadcast shape of the inputs.
    """
    wi = _direction(np.asarray(theta_i, float), np.asarray(phi_i, float))
    wv = _direction(np.asarray(theta_v, float), np.asarray(phi_v, float))
    wi, wv = np.broadcast_arrays(wi, wv)
    h = wi + wv
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    theta_h = np.arccos(np.clip(h[..., 2], -1.0, 1.0))
    phi_h = np.arctan2(h[..., 1], h[..., 0])
    # rotate i by -phi_h about z
    c, s = np.cos(phi_h), np.sin(phi_h)
    x = wi[..., 0] * c + wi[..., 1] * s
    y = -wi[..., 0] * s + wi[..., 1] * c
    z = wi[..., 2]
    # then by -theta_h about y
    c, s = np.cos(theta_h), np.sin(theta_h)
    dx = x * c - z * s
    dz = x * s + z * c
    theta_d = np.arccos(np.clip(dz, -1.0, 1.0))
    phi_d = np.arctan2(y, dx)
    return theta_h, phi_h, theta_d, phi_d


def merl_coordinates(theta_h: ArrayLike, theta_d: ArrayLike, phi_d: ArrayLike) -> tuple[NDArray, ...]:
    """Continuous bin coordinates ``(u_h, u_d, u_p)`` of half/difference angles (radians).

    ``u_h = sqrt(90 * theta_h_deg)``, ``u_d = theta_d_deg`` and ``u_p = phi_d_deg`` folded into
    ``[0, 180)``; the nearest-bin index of each is its integer part.
    """
    th = np.degrees(np.maximum(np.asarray(theta_h, float), 0.0))
    td = np.degrees(np.asarray(theta_d, float))
    pd = np.mod(np.degrees(np.asarray(phi_d, float)), 180.0)
    return np.sqrt(90.0 * th), td, pd


def merl_sample_angles() -> tuple[NDArray, NDArray, NDArray]:
    """Angles in radians of the MERL samples: ``theta_h (90,)``, ``theta_d (90,)``, ``phi_d (180,)``.

    Sample ``k`` lies at coordinate ``k``: ``theta_h = (k / 90)**2 * 90`` degrees, ``theta_d = k``
    degrees and ``phi_d = k`` degrees. A writer of synthetic files evaluates its function there.
    """
    k_h = np.arange(MERL_DIMS[0], dtype=float)
    return (
        np.radians(k_h**2 / 90.0),
        np.radians(np.arange(MERL_DIMS[1], dtype=float)),
        np.radians(np.arange(MERL_DIMS[2], dtype=float)),
    )


def _gather(values: NDArray, ih: NDArray, id_: NDArray, ip: NDArray) -> NDArray:
    """``values[c, ih, id, ip]`` for every channel: shape ``(3, *ih.shape)``."""
    return values[:, ih, id_, ip]


def lookup_merl(
    values: ArrayLike,
    theta_h: ArrayLike,
    theta_d: ArrayLike,
    phi_d: ArrayLike,
    lookup: Literal["nearest", "linear"] = "linear",
) -> tuple[NDArray, NDArray]:
    """Look up BRDF values in a MERL array at half/difference angles (radians), vectorised.

    Parameters
    ----------
    values
        ``(3, 90, 90, 180)`` BRDF values (already scaled); negative entries are missing.
    theta_h, theta_d, phi_d
        Half/difference angles, broadcast together.
    lookup
        ``"nearest"`` (the MERL reference reader's bins) or ``"linear"`` (trilinear); see the
        module notes.

    Returns
    -------
    rgb, missing
        ``(3, *shape)`` values (0 where missing) and the boolean mask of missing values.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.shape != MERL_SHAPE:
        raise BRDFValueError(f"a MERL array has shape {MERL_SHAPE}, got {values.shape}")
    u_h, u_d, u_p = np.broadcast_arrays(*merl_coordinates(theta_h, theta_d, phi_d))
    nh, nd, np_ = MERL_DIMS
    if lookup == "nearest":
        ih = np.clip(np.floor(u_h + _EDGE_EPS), 0, nh - 1).astype(np.int64)
        id_ = np.clip(np.floor(u_d + _EDGE_EPS), 0, nd - 1).astype(np.int64)
        ip = np.clip(np.floor(u_p + _EDGE_EPS), 0, np_ - 1).astype(np.int64)
        rgb = _gather(values, ih, id_, ip)
        missing = rgb < 0
        return np.where(missing, 0.0, rgb), missing
    if lookup != "linear":
        raise BRDFValueError(f"MERL lookup must be 'nearest' or 'linear', got {lookup!r}")

    def axis(u: NDArray, n: int, periodic: bool) -> tuple[NDArray, NDArray, NDArray]:
        base = np.floor(u)
        frac = u - base
        lo = base.astype(np.int64)
        if periodic:
            return lo % n, (lo + 1) % n, frac
        lo_c = np.clip(lo, 0, n - 1)
        hi_c = np.clip(lo + 1, 0, n - 1)
        frac = np.where(lo >= n - 1, 0.0, frac)
        return lo_c, hi_c, frac

    h0, h1, fh = axis(u_h, nh, False)
    d0, d1, fd = axis(u_d, nd, False)
    p0, p1, fp = axis(u_p, np_, True)
    total = np.zeros((3, *u_h.shape))
    weight = np.zeros((3, *u_h.shape))
    for ih, wh in ((h0, 1.0 - fh), (h1, fh)):
        for id_, wd in ((d0, 1.0 - fd), (d1, fd)):
            for ip, wp in ((p0, 1.0 - fp), (p1, fp)):
                corner = _gather(values, ih, id_, ip)
                w = np.where(corner >= 0, wh * wd * wp, 0.0)
                total += w * np.maximum(corner, 0.0)
                weight += w
    missing = weight <= 1e-12
    rgb = np.where(missing, 0.0, total / np.where(missing, 1.0, weight))
    return rgb, missing


def _read_values(path: Path) -> NDArray:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if len(data) < _HEADER_BYTES:
        other = sniff_format(data[:16])
        what = f"a {other} file" if other else f"only {len(data)} bytes long"
        raise BRDFFormatError(path, f"is {what}, not a MERL .binary BRDF (no 12-byte header)")
    dims = tuple(int(x) for x in np.frombuffer(data[:_HEADER_BYTES], dtype="<i4"))
    if dims != MERL_DIMS:
        other = sniff_format(data[:16])
        hint = f" (it is a {other} file)" if other else ""
        raise BRDFFormatError(
            path, f"has header dimensions {dims}; a MERL .binary BRDF has {MERL_DIMS}{hint}"
        )
    if len(data) != _FILE_BYTES:
        kind = "truncated" if len(data) < _FILE_BYTES else "too long"
        raise BRDFFormatError(
            path,
            f"{kind}: a MERL .binary BRDF is {_FILE_BYTES} bytes (12-byte header and "
            f"{_N_VALUES} float64 values), this file has {len(data)}",
        )
    raw = np.frombuffer(data, dtype="<f8", offset=_HEADER_BYTES).reshape(MERL_SHAPE)
    bad = ~np.isfinite(raw)
    if bad.any():
        flat = int(np.flatnonzero(bad)[0])
        raise BRDFFormatError(
            path, f"holds {int(bad.sum())} NaN or infinite values (first at value index {flat})"
        )
    # scale the stored values; missing (negative) ones stay negative
    return np.where(raw < 0, -1.0, raw * MERL_SCALE[:, None, None, None])


def read_merl(
    path: str | os.PathLike[str],
    name: str | None = None,
    lookup: Literal["nearest", "linear"] = "linear",
) -> BRDFTable:
    """Read a MERL ``.binary`` BRDF and tabulate it on the UTIA grid.

    Parameters
    ----------
    path
        The ``.binary`` file.
    name
        Table name; defaults to the file stem.
    lookup
        ``"linear"`` (trilinear between MERL samples) or ``"nearest"`` (the MERL reference
        reader's bin rule); see the module notes.

    Raises
    ------
    BRDFFormatError
        Naming the file: wrong header dimensions, truncated or over-long file, NaN/Inf values.
    """
    path = Path(path)
    values = _read_values(path)
    ti, pi, tv, pv = np.meshgrid(
        np.radians(THETAS_DEG), np.radians(PHIS_DEG), np.radians(THETAS_DEG), np.radians(PHIS_DEG),
        indexing="ij",
    )
    theta_h, _, theta_d, phi_d = half_diff_angles(ti, pi, tv, pv)
    rgb, missing = lookup_merl(values, theta_h, theta_d, phi_d, lookup=lookup)
    n_missing = int(missing.sum())
    if n_missing:
        warnings.warn(
            f"{path}: {n_missing} of {missing.size} tabulated values fall on missing MERL "
            "measurements and were set to 0",
            RuntimeWarning,
            stacklevel=2,
        )
    assert rgb.shape == (3, N_THETA, N_PHI, N_THETA, N_PHI)
    metadata = {
        "source": str(path),
        "format": "MERL",
        "merl_lookup": lookup,
        "merl_missing_values": n_missing,
    }
    return BRDFTable(rgb, name=name or path.stem, metadata=metadata)


def write_merl(values: ArrayLike, path: str | os.PathLike[str]) -> Path:
    """Write BRDF values ``(3, 90, 90, 180)`` as a MERL ``.binary`` file, atomically.

    ``values`` are BRDF values (the channel scales are divided out before storing); negative
    entries are stored as ``-1`` (missing). Used to build test files from analytic functions
    sampled at `merl_sample_angles`.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.shape != MERL_SHAPE:
        raise BRDFValueError(f"MERL values must have shape {MERL_SHAPE}, got {v.shape}")
    if not np.isfinite(v).all():
        raise BRDFValueError("MERL values must be finite")
    raw = np.where(v < 0, -1.0, v / MERL_SCALE[:, None, None, None])
    header = np.asarray(MERL_DIMS, dtype="<i4").tobytes()
    return write_bytes_atomic(path, header + np.ascontiguousarray(raw, dtype="<f8").tobytes())
