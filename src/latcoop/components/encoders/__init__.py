"""Built-in encoders (one class per file)."""
