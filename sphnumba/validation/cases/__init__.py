"""Validation cases, one module each; a module contributes the tuple ``CASES``."""
