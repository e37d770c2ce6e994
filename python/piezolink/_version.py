"""Version of the Python package: equal to the C library's (pl_version), checked at import."""
__version__ = "0.1.0"
