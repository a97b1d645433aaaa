"""pytest plugin for image-regression testing of Mitsuba renderings (filled in by the rendering work)."""
