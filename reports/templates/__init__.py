"""Report templates, installed as the package ``brdfval.reports.templates``."""
