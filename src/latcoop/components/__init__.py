"""Built-in components; every module below registers itself on import."""
