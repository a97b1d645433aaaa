"""brdfval: anisotropic BRDF tables, sparse sampling, reconstruction, rendering and validation."""

__version__ = "0.1.0"
