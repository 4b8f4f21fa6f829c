"""facerender: the Algebra of Facial Expressions on MPEG-4 FAPs, rendered headlessly on a procedural face.

The algebra is available at the top level (``facerender.FacialState``, ``facerender.add``, ...) and
``facerender.render(state, size=512, view="front")`` renders a state; all are imported on first use
so that the command line starts fast.
"""

__version__ = "0.1.0"

_ALGEBRA = ("FacialState", "Layer", "add", "blend", "amplify", "negate", "overlap", "overlap_all")
_LANGUAGE = ("evaluate",)


def __getattr__(name):
    """The algebra and the language at the top level, imported on first use."""
    if name in _ALGEBRA:
        from . import algebra

        return getattr(algebra, name)
    if name in _LANGUAGE:
        from . import language

        return getattr(language, name)
    if name == "render":  # the module is callable: facerender.render(state, size=512, view="front")
        import importlib

        return importlib.import_module(".render", __name__)
    raise AttributeError(f"module 'facerender' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_ALGEBRA) + list(_LANGUAGE) + ["render"])
