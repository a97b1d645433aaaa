"""Choosing and importing the Mitsuba variant, in one place.

Order of preference: ``cuda_ad_rgb`` when a CUDA device works, else ``llvm_ad_rgb`` when a
libLLVM that drjit can use is found, else ``scalar_rgb`` with one warning saying what to install.
``BRDFVAL_VARIANT`` (or the CLI's ``--variant``, which sets it) overrides the choice. A variant
the caller has already set (``mi.set_variant``) is kept: `import_mitsuba` chooses only when none
is active, so a test or script in ``scalar_rgb`` or a spectral variant is never switched.

Debian's libLLVM 14 and 15 crash drjit's JIT ("Cannot select fminimum"); 19 works. drjit reads
``DRJIT_LIBLLVM_PATH`` when it is first imported, so this module sets it before importing drjit.
"""

from __future__ import annotations

import contextlib
import glob
import os
import re
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from types import ModuleType

from brdfval.errors import BRDFValueError

__all__ = [
    "find_libllvm",
    "select_variant",
    "import_mitsuba",
    "rgb_variant",
    "is_rgb_variant",
    "variant_report",
    "VariantReport",
    "MIN_LLVM_MAJOR",
]

MIN_LLVM_MAJOR = 16
_LIBRARY_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib64",
    "/usr/lib",
    "/usr/local/lib",
    "/opt/homebrew/opt/llvm/lib",
    "/usr/local/opt/llvm/lib",
)


@dataclass
class VariantReport:
    """What `select_variant` found and chose, for ``brdfval doctor``."""

    variant: str
    reason: str
    libllvm: str | None
    libllvm_candidates: list[str] = field(default_factory=list)
    rejected_libllvm: list[str] = field(default_factory=list)
    cuda: bool = False


_report: VariantReport | None = None
_mitsuba: ModuleType | None = None


def _llvm_major(path: str) -> int | None:
    name = os.path.basename(path)
    match = re.search(r"LLVM[-.]?(\d+)", name) or re.search(r"\.so\.(\d+)", name)
    return int(match.group(1)) if match else None


def find_libllvm() -> tuple[str | None, list[str], list[str]]:
    """Newest usable libLLVM: ``(path or None, candidates seen, candidates rejected as too old)``.

    An existing ``DRJIT_LIBLLVM_PATH`` that points at a file wins.
    """
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env and os.path.isfile(env):
        return env, [env], []
    seen: list[str] = []
    for folder in _LIBRARY_DIRS:
        seen += glob.glob(os.path.join(folder, "libLLVM*.so*"))
        seen += glob.glob(os.path.join(folder, "llvm-*", "lib", "libLLVM*.so*"))
        seen += glob.glob(os.path.join(folder, "libLLVM*.dylib"))
    seen = sorted(set(seen))
    usable = [p for p in seen if (_llvm_major(p) or 0) >= MIN_LLVM_MAJOR]
    rejected = [p for p in seen if p not in usable]
    usable.sort(key=lambda p: (_llvm_major(p) or 0, -len(p)), reverse=True)
    return (usable[0] if usable else None), seen, rejected


def _cuda_works() -> bool:
    if os.environ.get("BRDFVAL_NO_CUDA"):
        return False
    if not (glob.glob("/dev/nvidia*") or os.environ.get("CUDA_VISIBLE_DEVICES")):
        return False
    try:
        import drjit as dr

        return bool(dr.has_backend(dr.JitBackend.CUDA))
    except Exception:
        return False


def select_variant(override: str | None = None) -> VariantReport:
    """Choose the Mitsuba variant (see module docstring); sets ``DRJIT_LIBLLVM_PATH``."""
    global _report
    libllvm, seen, rejected = find_libllvm()
    if libllvm:
        os.environ["DRJIT_LIBLLVM_PATH"] = libllvm
    requested = override or os.environ.get("BRDFVAL_VARIANT")
    cuda = False
    if requested:
        report = VariantReport(requested, "requested (BRDFVAL_VARIANT or --variant)", libllvm, seen, rejected)
    else:
        cuda = _cuda_works()
        if cuda:
            report = VariantReport("cuda_ad_rgb", "a CUDA device works", libllvm, seen, rejected, True)
        elif libllvm:
            report = VariantReport("llvm_ad_rgb", f"usable libLLVM found: {libllvm}", libllvm, seen, rejected)
        else:
            report = VariantReport(
                "scalar_rgb",
                "no CUDA device and no libLLVM >= 16; rendering will be about 1000x slower",
                None,
                seen,
                rejected,
            )
            warnings.warn(
                "brdfval: falling back to Mitsuba's scalar_rgb variant (very slow). Install a "
                "recent libLLVM (Debian/Ubuntu: apt-get install libllvm19) or set "
                "DRJIT_LIBLLVM_PATH to a libLLVM >= 16.",
                RuntimeWarning,
                stacklevel=2,
            )
    report.cuda = cuda
    _report = report
    return report


def import_mitsuba(variant: str | None = None) -> ModuleType:
    """Import Mitsuba and return the module, with ``variant`` set, else the active variant, else
    the chosen one (`select_variant`).

    Without ``variant`` a variant the caller has set is never replaced: only when none is active
    is the project's choice set (idempotent).
    """
    global _mitsuba
    if variant is None:
        if _mitsuba is not None:
            return _mitsuba
        loaded = sys.modules.get("mitsuba")
        if loaded is not None and loaded.variant() is not None:  # the caller's choice
            _mitsuba = loaded
            return loaded
    report = _report if (_report is not None and variant is None) else select_variant(variant)
    import mitsuba as mi

    if mi.variant() != report.variant:
        if report.variant not in mi.variants():
            raise BRDFValueError(
                f"Mitsuba variant {report.variant!r} is not available; available: {mi.variants()}"
            )
        mi.set_variant(report.variant)
    _mitsuba = mi
    return mi


def is_rgb_variant(variant: str | None) -> bool:
    """Whether ``variant`` evaluates BSDFs as unpolarized RGB (what tabulating a BSDF needs)."""
    return variant is not None and "rgb" in variant and "polarized" not in variant


@contextlib.contextmanager
def rgb_variant() -> Iterator[ModuleType]:
    """Mitsuba in an unpolarized RGB variant for the block, the caller's variant restored after.

    The active variant when it is one (`is_rgb_variant`), else the project's RGB choice: the
    ``llvm_ad_rgb`` family when libLLVM is usable (``cuda_ad_rgb`` when chosen), else
    ``scalar_rgb``. For readers that tabulate through Mitsuba's own BSDFs (``measured``), which
    must not switch a user working in a spectral or polarized variant.
    """
    mi = import_mitsuba()
    if is_rgb_variant(mi.variant()):
        yield mi
        return
    chosen = variant_report().variant
    target = chosen if is_rgb_variant(chosen) else ("llvm_ad_rgb" if "llvm_ad_rgb" in mi.variants()
                                                    and find_libllvm()[0] else "scalar_rgb")
    if target not in mi.variants():
        raise BRDFValueError(f"an RGB Mitsuba variant is needed ({target!r}); available: {mi.variants()}")
    with mi.scoped_set_variant(target):
        yield mi


def variant_report() -> VariantReport:
    """The report of the last selection (selecting now if none was made)."""
    return _report if _report is not None else select_variant()
