"""Mitsuba 3 plugins of brdfval, installed as the package ``brdfval_mitsuba``.

``import brdfval_mitsuba`` (after choosing a Mitsuba variant) registers the ``utia`` BSDF.
"""
