"""Data model and file formats: the UTIA angular grid, BRDF tables, lookup, formats, database."""
