"""Built-in heads (one class per file)."""
