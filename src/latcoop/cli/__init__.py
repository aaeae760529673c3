"""The command line: ``latcoop`` and its subcommands.

It owns argument parsing and the one-line errors (``main``), ``latcoop show`` (``show``), the
``latcoop data ...`` subcommands (``data_commands``), the plugin table (``plugins_table``) and
the demo (``demo``). The top layer: it may import any other, and nothing imports it.
"""
