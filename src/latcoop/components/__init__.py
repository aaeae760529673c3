"""The built-in components: encoders, compensators, fusers and detection heads.

Every module below registers itself on import (``latcoop.core.registry``). The four kinds are
independent of one another (an import-linter contract): what two kinds share lives in
``latcoop.core``. They may import ``latency``, ``geometry`` and ``core``.
"""
