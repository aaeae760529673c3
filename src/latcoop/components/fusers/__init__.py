"""Built-in fusers (one class per file)."""
