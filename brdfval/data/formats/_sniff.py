"""Recognise a file's format from its first bytes, to catch files misnamed by extension."""

from __future__ import annotations

__all__ = ["sniff_format"]

_MAGICS = {
    b"v/1\x01": "OpenEXR",
    b"tensor_file\x00": "RGL-EPFL tensor (.bsdf)",
    b"\x89PNG": "PNG",
    b"\xff\xd8\xff": "JPEG",
    b"PK\x03\x04": "zip",
}


def sniff_format(head: bytes) -> str | None:
    """Name of the format whose magic number starts ``head``; None when no known magic matches."""
    for magic, name in _MAGICS.items():
        if head.startswith(magic):
            return name
    if head.lstrip()[:1] in (b"{", b"["):
        return "JSON"
    return None
