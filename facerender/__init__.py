"""facerender: the Algebra of Facial Expressions on MPEG-4 FAPs, rendered headlessly on a procedural face."""

__version__ = "0.1.0"
