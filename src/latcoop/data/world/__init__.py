"""The embedded synthetic V2X world."""
