import subprocess
import sys

import brdfval


def test_every_public_name_resolves():
    for name in brdfval.__all__:
        assert getattr(brdfval, name) is not None, name


def test_import_is_cheap():
    heavy = "('mitsuba', 'drjit', 'colour')"
    code = f"import sys, brdfval; print(any(m.startswith({heavy}) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
