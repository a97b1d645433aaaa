"""Raw gonioreflectometer measurements: 81 x 81 light/view directions (Filip & Vavra 2014, Section 3).

The measuring device records 81 directions per hemisphere (the sampling of Sattler et al. 2003):
elevations 0, 15, 30, 45, 60 and 75 degrees with 1, 6, 12, 18, 20 and 24 azimuths evenly spaced
from ``phi = 0`` (SPEC, "Raw measurements"), and every light/view pair of them: 6,561 RGB samples.
They are resampled to the uniform 6 x 48 grid by `brdfval.preprocessing.resample`.

File formats
------------
``.npz`` (numpy archive, written compressed, read with ``allow_pickle=False``), named arrays:

=================  =========  =================================================================
array              shape      content
=================  =========  =================================================================
``header``         ``()``     JSON text: ``{"format": "brdfval-raw", "version": 1, "name": ...,
                              "metadata": {...}, "sample_fields": [...]}``
``theta_i_deg``    ``(n,)``   light elevation of each sample, degrees
``phi_i_deg``      ``(n,)``   light azimuth, degrees, counter-clockwise from the tangent
``theta_v_deg``    ``(n,)``   view elevation
``phi_v_deg``      ``(n,)``   view azimuth
``rgb``            ``(n, 3)`` BRDF value (cosine factor not included), relative scale
``field_<NAME>``   ``(n,)``   optional per-sample metadata, for example ``field_exposure``
=================  =========  =================================================================

``.csv``: a header line ``theta_i_deg,phi_i_deg,theta_v_deg,phi_v_deg,r,g,b[,<field>...]`` and
one sample a line; lines starting with ``#`` are comments (the writer puts the JSON header in
the first one).

Samples may come in any order: each is matched to its light/view pair of the 81 x 81 sampling
(within 0.01 degree). Reading refuses, naming the file and the fault: a file that is not of the
format, arrays of mismatched lengths, directions that are not of the sampling, missing or
repeated pairs, and NaN or infinite values.
"""

from __future__ import annotations

import csv
import io
import json
import os
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats._atomic import atomic_path, check_target, write_text_atomic
from brdfval.data.formats._sniff import FileKind
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = [
    "RAW_THETAS_DEG",
    "RAW_PHI_COUNTS",
    "N_RAW_DIRECTIONS",
    "N_RAW_PAIRS",
    "RAW_FORMAT",
    "RAW_EXTENSIONS",
    "RAW_NPZ_FILE",
    "RAW_CSV_FILE",
    "RawMeasurement",
    "raw_directions",
    "raw_direction_index",
    "raw_pair_angles",
    "raw_from_function",
    "raw_from_table",
    "raw_from_material",
    "add_noise",
    "read_raw",
    "write_raw",
    "check_raw_target",
]

RAW_THETAS_DEG: tuple[float, ...] = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
RAW_PHI_COUNTS: tuple[int, ...] = (1, 6, 12, 18, 20, 24)
N_RAW_DIRECTIONS = sum(RAW_PHI_COUNTS)  # 81
N_RAW_PAIRS = N_RAW_DIRECTIONS**2  # 6561
RAW_FORMAT = "brdfval-raw"
RAW_VERSION = 1
RAW_EXTENSIONS = (".npz", ".csv")
_TOLERANCE_DEG = 0.01
_CSV_COLUMNS = ("theta_i_deg", "phi_i_deg", "theta_v_deg", "phi_v_deg", "r", "g", "b")
#: The first bytes `write_raw` gives a ``.csv``: the header comment, its keys sorted.
_CSV_HEAD = b'# {"format": "' + RAW_FORMAT.encode() + b'"'
#: The first member `write_raw` stores in a ``.npz``; a zip's local header holds its name at 30.
_NPZ_FIRST_MEMBER = b"header.npy"
#: What an existing file must be for `write_raw` to replace it: a raw measurement it wrote (the
#: ``.npz`` a zip whose first member is ``header.npy``, the ``.csv`` starting with the JSON header
#: comment), so that ``--out classes.csv`` or a foreign archive is refused, never overwritten.
RAW_NPZ_FILE = FileKind("a brdfval raw measurement (.npz archive whose first member is header.npy)",
                        lambda head, size: head.startswith(b"PK\x03\x04")
                        and head[30:30 + len(_NPZ_FIRST_MEMBER)] == _NPZ_FIRST_MEMBER)
RAW_CSV_FILE = FileKind("a brdfval raw measurement (.csv starting with its '# {\"format\": "
                        "\"brdfval-raw\"' header)", lambda head, size: head.startswith(_CSV_HEAD))


def raw_directions() -> tuple[NDArray, NDArray]:
    """The 81 directions of one hemisphere as ``(theta_deg, phi_deg)`` arrays, in index order.

    Elevation-major: index 0 is the normal, then the 6 azimuths of 15 degrees, and so on; within
    an elevation the azimuths are ``360 k / n`` for ``k = 0..n-1``.
    """
    theta = np.concatenate([np.full(n, t) for t, n in zip(RAW_THETAS_DEG, RAW_PHI_COUNTS, strict=True)])
    phi = np.concatenate([np.arange(n) * (360.0 / n) for n in RAW_PHI_COUNTS])
    return theta, phi


def _ring_starts() -> NDArray:
    return np.concatenate([[0], np.cumsum(RAW_PHI_COUNTS)[:-1]]).astype(np.int64)


def raw_direction_index(theta_deg: ArrayLike, phi_deg: ArrayLike) -> NDArray:
    """Index in ``[0, 81)`` of each direction of the raw sampling, or -1 where it is not one.

    A direction matches when its elevation and azimuth are within 0.01 degree of a sampling
    direction (the azimuth of the normal is ignored; azimuths wrap at 360).
    """
    theta = np.asarray(theta_deg, dtype=np.float64)
    phi = np.mod(np.asarray(phi_deg, dtype=np.float64), 360.0)
    thetas = np.asarray(RAW_THETAS_DEG)
    counts = np.asarray(RAW_PHI_COUNTS)
    ring = np.clip(np.rint(theta / 15.0), 0, len(thetas) - 1).astype(np.int64)  # clipped before the cast
    ok = np.abs(theta - thetas[ring]) <= _TOLERANCE_DEG
    n = counts[ring]
    step = 360.0 / n
    k = np.rint(phi / step).astype(np.int64)
    ok &= (np.abs(phi - k * step) <= _TOLERANCE_DEG) | (np.abs(phi - 360.0) <= _TOLERANCE_DEG) | (ring == 0)
    k = np.where(ring == 0, 0, k % n)
    return np.where(ok, _ring_starts()[ring] + k, -1)


def raw_pair_angles() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Angles in degrees ``(theta_i, phi_i, theta_v, phi_v)`` of the 6,561 pairs, each ``(81, 81)``.

    Entry ``[a, b]`` is light direction ``a`` with view direction ``b`` (`raw_directions` order).
    """
    theta, phi = raw_directions()
    return (np.repeat(theta[:, None], N_RAW_DIRECTIONS, 1), np.repeat(phi[:, None], N_RAW_DIRECTIONS, 1),
            np.repeat(theta[None, :], N_RAW_DIRECTIONS, 0), np.repeat(phi[None, :], N_RAW_DIRECTIONS, 0))


@dataclass
class RawMeasurement:
    """One raw 81 x 81 measurement of an RGB BRDF.

    Parameters
    ----------
    rgb
        Array ``(81, 81, 3)``: ``rgb[a, b]`` is the value for light direction ``a`` and view
        direction ``b`` in `raw_directions` order (plain BRDF values, relative scale).
    name
        Material name.
    metadata
        Free-form facts about the measurement (device, date, source table, noise, ...).
    sample_fields
        Optional per-sample metadata, each an ``(81, 81)`` array (for example ``exposure``).
    """

    rgb: NDArray
    name: str = "unnamed"
    metadata: dict[str, Any] = field(default_factory=dict)
    sample_fields: dict[str, NDArray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rgb = np.asarray(self.rgb, dtype=np.float64)
        shape = (N_RAW_DIRECTIONS, N_RAW_DIRECTIONS, 3)
        if rgb.shape != shape:
            raise BRDFValueError(f"raw measurement values must have shape {shape}, got {rgb.shape}")
        bad = ~np.isfinite(rgb)
        if bad.any():
            a, b, c = (int(x[0]) for x in np.nonzero(bad))
            raise BRDFValueError(
                f"raw measurement {self.name!r} holds {int(bad.sum())} NaN or infinite values, first at "
                f"light {a}, view {b}, channel {c}"
            )
        fields = {}
        for key, value in self.sample_fields.items():
            if not str(key).isidentifier():
                raise BRDFValueError(f"per-sample field name {key!r} must be an identifier")
            arr = np.asarray(value)
            if arr.shape != shape[:2]:
                raise BRDFValueError(
                    f"per-sample field {key!r} must have shape {shape[:2]}, got {arr.shape}"
                )
            fields[str(key)] = arr
        self.rgb = rgb
        self.sample_fields = fields

    @classmethod
    def from_samples(cls, directions_deg: ArrayLike, rgb: ArrayLike, name: str = "unnamed",
                     metadata: dict[str, Any] | None = None, **fields: ArrayLike) -> RawMeasurement:
        """Measurement from samples in any order: ``directions_deg (6561, 4)`` and ``rgb (6561, 3)``.

        Each row of ``directions_deg`` is ``(theta_i, phi_i, theta_v, phi_v)`` in degrees (the
        layout of a capture's direction list); ``fields`` are per-sample arrays ``(6561,)``, for
        example ``exposure=...``. The same checks as reading a file apply (missing or repeated
        pairs, directions not of the sampling, sizes, NaN) and raise `BRDFValueError`.
        """
        d = np.asarray(directions_deg, dtype=np.float64)
        if d.ndim != 2 or d.shape[1] != 4:
            raise BRDFValueError(f"raw sample directions must be an (n, 4) array, got shape {d.shape}")
        values = np.asarray(rgb, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != 3:
            raise BRDFValueError(f"raw sample values must be an (n, 3) RGB array, got shape {values.shape}")
        header = {"name": name, "metadata": dict(metadata or {})}
        return _assemble(None, header, [d[:, k] for k in range(4)], values,
                         {k: np.asarray(v).ravel() for k, v in fields.items()})

    @property
    def negative_count(self) -> int:
        """Number of negative values (measurement noise below zero; resampling floors them, counted)."""
        return int(np.count_nonzero(self.rgb < 0))

    @property
    def luminance(self) -> NDArray:
        """Rec.709 luminance ``(81, 81)``."""
        from brdfval.data.table import luminance

        return luminance(self.rgb, axis=2)

    def block(self, theta_i_index: int, theta_v_index: int) -> tuple[NDArray, NDArray, NDArray]:
        """The samples of one elevation pair: ``(phi_i_deg (n_i,), phi_v_deg (n_v,), rgb (n_i, n_v, 3))``."""
        starts = _ring_starts()
        a0, na = starts[theta_i_index], RAW_PHI_COUNTS[theta_i_index]
        b0, nb = starts[theta_v_index], RAW_PHI_COUNTS[theta_v_index]
        _, phi = raw_directions()
        return phi[a0:a0 + na], phi[b0:b0 + nb], self.rgb[a0:a0 + na, b0:b0 + nb]

    def __repr__(self) -> str:
        return (f"RawMeasurement(name={self.name!r}, range=[{self.rgb.min():.4g}, {self.rgb.max():.4g}], "
                f"fields={sorted(self.sample_fields)})")


# --- generation ------------------------------------------------------------------------------

def raw_from_function(fn: Callable[..., ArrayLike], name: str = "unnamed", **metadata: Any) -> RawMeasurement:
    """Raw measurement of an analytic BRDF ``fn(theta_i, phi_i, theta_v, phi_v) -> (..., 3)``.

    Angles are passed in radians as ``(81, 81)`` arrays (the `BRDFTable.from_function`
    convention), so the model is evaluated exactly at the raw directions.
    """
    angles = [np.radians(a) for a in raw_pair_angles()]
    rgb = np.asarray(fn(*angles), dtype=np.float64)
    return RawMeasurement(rgb, name=name, metadata=dict(metadata))


def raw_from_table(table: BRDFTable, **metadata: Any) -> RawMeasurement:
    """Raw measurement of a tabulated BRDF: the table's quadrilinear lookup at the raw directions.

    Directions of the raw sampling that are not grid nodes (the azimuths at 45 and 60 degrees)
    are interpolated by `brdfval.data.lookup.evaluate`, the database reader's lookup.
    """
    from brdfval.data.lookup import evaluate

    angles = [np.radians(a) for a in raw_pair_angles()]
    meta = {"source_table": table.name, **{k: v for k, v in table.metadata.items()
                                           if isinstance(v, (str, int, float, bool))}}
    meta.update(metadata)
    return RawMeasurement(evaluate(table, *angles), name=table.name, metadata=meta)


def raw_from_material(which: int | str, seed: int = 0, rotation_deg: float | None = None,
                      noise: float = 0.0, noise_seed: int | None = None) -> RawMeasurement:
    """Raw measurement of a material of the built-in database, its model evaluated exactly.

    The database's reflectance model (`brdfval.data.database.models.evaluate`) is evaluated at
    the 6,561 raw direction pairs with the specimen's true rotation (or ``rotation_deg``), so the
    ground truth on the grid is ``synthesize_material(which, seed)``.

    Parameters
    ----------
    which, seed
        Material (1-based index or name) and database seed.
    rotation_deg
        Override of the specimen rotation.
    noise, noise_seed
        Relative Gaussian measurement noise (see `add_noise`) and its seed.
    """
    from brdfval.data.database import material_spec
    from brdfval.data.database.models import evaluate

    # a NaN rotation made a measurement of zeros, a NaN or negative noise none at all, silently
    if rotation_deg is not None and not _finite(rotation_deg):
        raise BRDFValueError(f"rotation must be a finite number of degrees, got {rotation_deg!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BRDFValueError(f"database seed must be an integer >= 0, got {seed!r}")
    _check_noise(noise, "noise")
    spec = material_spec(which, seed)
    rotation = spec.rotation_deg if rotation_deg is None else float(rotation_deg)
    raw = raw_from_function(
        lambda ti, pi, tv, pv: evaluate(spec.params, ti, pi, tv, pv, rotation_deg=rotation),
        name=spec.name, source="brdfval synthetic database", category=spec.category,
        anisotropy=spec.anisotropy, rotation_deg=rotation, database_seed=int(seed),
    )
    if noise > 0:
        raw = add_noise(raw, relative=noise, seed=noise_seed)
    return raw


def _finite(x: object) -> bool:
    """Whether ``x`` is a finite real number (not a bool, a string or an array)."""
    return (not isinstance(x, bool) and isinstance(x, (int, float, np.integer, np.floating))
            and bool(np.isfinite(x)))


def _check_noise(level: object, name: str) -> None:
    if not _finite(level) or level < 0:
        raise BRDFValueError(f"{name} level must be a finite number >= 0, got {level!r}")


def add_noise(raw: RawMeasurement, relative: float = 0.0, absolute: float = 0.0,
              seed: int | None = None) -> RawMeasurement:
    """Copy of ``raw`` with Gaussian measurement noise (seeded, reproducible).

    Each value ``x`` becomes ``x (1 + relative N1) + absolute * mean(x) * N2`` with independent
    standard normal ``N1, N2`` per sample and channel; ``absolute`` is relative to the mean value.
    The noise settings are recorded in the metadata.
    """
    _check_noise(relative, "relative noise")
    _check_noise(absolute, "absolute noise")
    rng = np.random.default_rng(seed)
    x = raw.rgb
    noisy = x * (1.0 + relative * rng.standard_normal(x.shape))
    noisy = noisy + absolute * float(np.mean(np.abs(x))) * rng.standard_normal(x.shape)
    meta = {**raw.metadata, "noise_relative": float(relative), "noise_absolute": float(absolute),
            "noise_seed": seed}
    return RawMeasurement(noisy, name=raw.name, metadata=meta, sample_fields=dict(raw.sample_fields))


# --- files -----------------------------------------------------------------------------------

def _header(raw: RawMeasurement) -> str:
    return json.dumps({"format": RAW_FORMAT, "version": RAW_VERSION, "name": raw.name,
                       "metadata": raw.metadata, "sample_fields": sorted(raw.sample_fields)},
                      default=str, sort_keys=True)


def _flat_angles() -> list[NDArray]:
    return [a.ravel() for a in raw_pair_angles()]


_RAW_KINDS = {".npz": RAW_NPZ_FILE, ".csv": RAW_CSV_FILE}


def check_raw_target(path: str | os.PathLike[str]) -> Path:
    """Check that a raw measurement may be written to ``path``, before the work that makes it.

    Refused, naming the path: an extension other than ``.npz`` or ``.csv``
    (`brdfval.errors.BRDFFormatError`), and what `brdfval.data.formats._atomic.check_target`
    refuses (`brdfval.errors.BRDFPathError`: a folder, a path under a file, an existing file that
    is not a raw measurement of that extension).
    """
    path = Path(path)
    kind = _RAW_KINDS.get(path.suffix.lower())
    if kind is None:
        raise BRDFFormatError(path, f"cannot be written as a raw measurement: extension {path.suffix!r}; "
                                    f"use one of {', '.join(RAW_EXTENSIONS)}")
    return check_target(path, kind)


def write_raw(raw: RawMeasurement, path: str | os.PathLike[str]) -> Path:
    """Write ``raw`` to ``.npz`` or ``.csv`` (by extension), atomically (see the module notes).

    An existing non-empty file is replaced only when it is a raw measurement of that extension
    (`RAW_NPZ_FILE`, `RAW_CSV_FILE`); anything else, and another extension, is refused before
    writing (`check_raw_target`).
    """
    path = check_raw_target(path)
    suffix = path.suffix.lower()
    ti, pi, tv, pv = _flat_angles()
    rgb = raw.rgb.reshape(-1, 3)
    if suffix == ".npz":
        arrays = {"header": np.array(_header(raw)), "theta_i_deg": ti, "phi_i_deg": pi,
                  "theta_v_deg": tv, "phi_v_deg": pv, "rgb": rgb}
        arrays.update({f"field_{k}": v.ravel() for k, v in raw.sample_fields.items()})
        with atomic_path(path, RAW_NPZ_FILE) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path
    # .csv (check_raw_target admits no other extension)
    names = sorted(raw.sample_fields)
    buf = io.StringIO()
    buf.write("# " + _header(raw) + "\n")
    buf.write(",".join((*_CSV_COLUMNS, *names)) + "\n")
    cols = [ti, pi, tv, pv, rgb[:, 0], rgb[:, 1], rgb[:, 2],
            *(raw.sample_fields[n].ravel().astype(np.float64) for n in names)]
    np.savetxt(buf, np.stack(cols, axis=1), delimiter=",", fmt="%.17g")
    return write_text_atomic(path, buf.getvalue(), kind=RAW_CSV_FILE)


def _assemble(path: Path | None, header: dict, angles: list[NDArray], rgb: NDArray,
              fields: dict[str, NDArray]) -> RawMeasurement:
    """Match samples to the 81 x 81 pairs.

    Raises `BRDFFormatError` naming ``path`` on any inconsistency, or `BRDFValueError` when
    ``path`` is None (samples given in memory).
    """

    def fail(problem: str) -> BRDFFormatError | BRDFValueError:
        if path is None:
            return BRDFValueError(f"raw samples: {problem}")
        return BRDFFormatError(path, problem)

    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise fail(f"rgb must have 3 columns (R, G, B), got shape {rgb.shape}")

    n = rgb.shape[0]
    lengths = {"theta_i_deg": angles[0].size, "phi_i_deg": angles[1].size, "theta_v_deg": angles[2].size,
               "phi_v_deg": angles[3].size, "rgb": n, **{f"field {k}": v.size for k, v in fields.items()}}
    if len(set(lengths.values())) != 1:
        raise fail("arrays have mismatched sizes: "
                   + ", ".join(f"{k} {v}" for k, v in lengths.items()))
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise fail(f"rgb must have 3 columns (R, G, B), got shape {rgb.shape}")
    for label, arr in (("direction angles", np.concatenate(angles)), ("rgb values", rgb)):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise fail(f"holds {int(bad.sum())} NaN or infinite {label}")
    a = raw_direction_index(angles[0], angles[1])
    b = raw_direction_index(angles[2], angles[3])
    off = (a < 0) | (b < 0)
    if off.any():
        k = int(np.nonzero(off)[0][0])
        which, j = ("light", 0) if a[k] < 0 else ("view", 2)
        raise fail(f"{int(off.sum())} samples have directions outside the 81-direction sampling; first: "
                   f"sample {k}, {which} direction (theta, phi) = "
                   f"({angles[j][k]:g}, {angles[j + 1][k]:g}) deg")
    pair = a * N_RAW_DIRECTIONS + b
    counts = np.bincount(pair, minlength=N_RAW_PAIRS)
    if (counts > 1).any():
        dup = int(np.nonzero(counts > 1)[0][0])
        raise fail(f"{int((counts > 1).sum())} light/view pairs appear more than once; "
                   f"first: {_describe_pair(dup)}")
    if (counts == 0).any():
        missing = np.nonzero(counts == 0)[0]
        raise fail(f"missing {missing.size} of the {N_RAW_PAIRS} light/view pairs "
                   f"(has {n} samples); first missing: {_describe_pair(int(missing[0]))}")
    order = np.argsort(pair)
    values = rgb[order].reshape(N_RAW_DIRECTIONS, N_RAW_DIRECTIONS, 3)
    sample_fields = {k: v[order].reshape(N_RAW_DIRECTIONS, N_RAW_DIRECTIONS) for k, v in fields.items()}
    try:
        return RawMeasurement(values, name=str(header.get("name", path.stem if path else "unnamed")),
                              metadata=dict(header.get("metadata", {})), sample_fields=sample_fields)
    except BRDFValueError as exc:
        raise fail(str(exc)) from None


def _describe_pair(pair: int) -> str:
    theta, phi = raw_directions()
    a, b = divmod(pair, N_RAW_DIRECTIONS)
    return (f"light (theta, phi) = ({theta[a]:g}, {phi[a]:g}) deg, "
            f"view (theta, phi) = ({theta[b]:g}, {phi[b]:g}) deg")


def _parse_header(path: Path, text: str) -> dict:
    try:
        header = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise BRDFFormatError(path, f"header is not valid JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != RAW_FORMAT:
        raise BRDFFormatError(path, f"header does not declare format {RAW_FORMAT!r}")
    version = header.get("version", 0)
    if type(version) is not int:
        raise BRDFFormatError(path, f"header version {version!r} is not an integer")
    if version > RAW_VERSION:
        raise BRDFFormatError(path, f"format version {version} is newer than this reader ({RAW_VERSION})")
    if not isinstance(header.get("metadata", {}), dict):
        raise BRDFFormatError(path, f"header metadata {header['metadata']!r} is not an object")
    if not isinstance(header.get("name", ""), str):
        raise BRDFFormatError(path, f"header name {header['name']!r} is not a string")
    return header


def _numbers(path: Path, name: str, array: NDArray) -> NDArray:
    """``array`` as float64, refusing strings, objects, complex numbers and dates by name."""
    if array.dtype.kind not in "iuf":
        raise BRDFFormatError(path, f"array {name!r} holds {array.dtype} values, not numbers")
    return np.asarray(array, dtype=np.float64)


def _read_npz(path: Path) -> RawMeasurement:
    if not zipfile.is_zipfile(path):
        raise BRDFFormatError(path, "is not a numpy .npz archive (brdfval raw measurement)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (ValueError, OSError, EOFError, OverflowError, MemoryError, zipfile.BadZipFile, zlib.error) as exc:
        # a damaged member: bad CRC or deflate stream (zlib.error), a .npy header that lies
        raise BRDFFormatError(path, f"cannot be read as a .npz archive ({type(exc).__name__}: "
                                    f"{exc})") from None
    required = ("header", "theta_i_deg", "phi_i_deg", "theta_v_deg", "phi_v_deg", "rgb")
    absent = [k for k in required if k not in arrays]
    if absent:
        raise BRDFFormatError(path, f"is not a brdfval raw measurement: arrays {absent} are missing "
                                    f"(has {sorted(arrays)})")
    if arrays["header"].dtype.kind != "U" or arrays["header"].shape != ():
        raise BRDFFormatError(path, "array 'header' is not one JSON text")
    header = _parse_header(path, str(arrays["header"]))
    angles = [_numbers(path, k, arrays[k]).ravel() for k in required[1:5]]
    fields = {k[len("field_"):]: np.asarray(v).ravel() for k, v in arrays.items() if k.startswith("field_")}
    rgb = _numbers(path, "rgb", arrays["rgb"])
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise BRDFFormatError(path, f"rgb must be an (n, 3) array of R, G, B, got shape {rgb.shape}")
    return _assemble(path, header, angles, rgb, fields)


def _read_csv(path: Path) -> RawMeasurement:
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet may add a BOM
    except UnicodeDecodeError:
        raise BRDFFormatError(path, "is not a text (CSV) file") from None
    if "\0" in text:
        raise BRDFFormatError(path, "is not a text (CSV) file (it holds NUL bytes)")
    lines = text.splitlines()
    header: dict = {"format": RAW_FORMAT, "name": path.stem}
    comments = [ln[1:].strip() for ln in lines if ln.startswith("#")]
    if comments and comments[0].startswith("{"):
        header = _parse_header(path, comments[0])
    body = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    if not body:
        raise BRDFFormatError(path, "holds no column header and no samples")
    try:
        columns = [c.strip() for c in next(csv.reader([body[0]]))]
    except csv.Error as exc:
        raise BRDFFormatError(path, f"has a malformed column header ({exc})") from None
    if tuple(columns[:7]) != _CSV_COLUMNS:
        raise BRDFFormatError(path, f"first columns must be {','.join(_CSV_COLUMNS)}, "
                                    f"got {','.join(columns)}")
    try:
        data = np.loadtxt(io.StringIO("\n".join(body[1:])), delimiter=",", ndmin=2,
                          dtype=np.float64) if len(body) > 1 else np.zeros((0, len(columns)))
    except ValueError as exc:
        raise BRDFFormatError(path, f"has a malformed sample line ({exc})") from None
    if data.shape[1] != len(columns):
        raise BRDFFormatError(path, f"sample lines have {data.shape[1]} values, the header names "
                                    f"{len(columns)} columns")
    angles = [data[:, i] for i in range(4)]
    fields = {c: data[:, 7 + i] for i, c in enumerate(columns[7:])}
    return _assemble(path, header, angles, data[:, 4:7], fields)


def read_raw(path: str | os.PathLike[str]) -> RawMeasurement:
    """Read a raw measurement from ``.npz`` or ``.csv`` (see the module notes).

    Raises
    ------
    BRDFFormatError
        Naming the file and the fault: not of the format, mismatched array sizes, directions not
        of the 81-direction sampling, missing or repeated light/view pairs, NaN values.
    """
    path = Path(path)
    if not path.exists():
        raise BRDFFormatError(path, "does not exist")
    if path.is_dir():
        raise BRDFFormatError(path, "is a folder, not a raw measurement file")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _read_npz(path)
    if suffix == ".csv":
        return _read_csv(path)
    raise BRDFFormatError(path, f"has extension {suffix!r}; raw measurements are "
                                f"{' or '.join(RAW_EXTENSIONS)} files")
