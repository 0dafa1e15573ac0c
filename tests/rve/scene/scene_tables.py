"""Scene tables shared by the scene tests."""


def _ellipse(**kw):
    """A ``[[grains.templates]]`` table of a 2:1 ellipse with extra keys ``kw``."""
    return {"shape": "ellipse", "a": 1.0, "b": 0.5, **kw}
