"""bridgetwin: point clouds of bridges to IFC 4.3 models for maintenance."""

__version__ = "0.1.0"
