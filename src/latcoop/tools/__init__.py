"""Command-line tools built on the library: the compensator cost table, the `latcoop data ...`
subcommands and the world statistics. Nothing in the library imports from here."""
