"""fiberdem: fiber models in the discrete element method (rigid and completely flexible fibers),
checked against exact references in a native engine, LIGGGHTS and YADE."""

__version__ = "0.1.0"

from .scene import ContactLaw, Scene  # noqa: E402

__all__ = ["ContactLaw", "Scene", "__version__"]
