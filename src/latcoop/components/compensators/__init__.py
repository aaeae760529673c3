"""Built-in compensators (one class per file)."""
