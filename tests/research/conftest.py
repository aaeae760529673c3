"""The research area's packages (research/) import as top-level modules in these tests."""

import sys
from pathlib import Path

RESEARCH = Path(__file__).resolve().parents[2] / "research"
if str(RESEARCH) not in sys.path:
    sys.path.insert(0, str(RESEARCH))
