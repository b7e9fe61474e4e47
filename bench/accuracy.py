"""Accuracy against its cost: runs ``texgen bench accuracy`` (renderer/accuracy_report.py),
which writes docs/accuracy-cost.md and docs/accuracy-cost.png.

    .venv/bin/python bench/accuracy.py [--size 256] [--runs 7] [--samples 4]
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from renderer.accuracy_report import main

if __name__ == "__main__":
    sys.exit(main())
