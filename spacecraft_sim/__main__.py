"""`python -m spacecraft_sim ...`: the offline command (see cli.py)."""
import sys

from .cli import main

sys.exit(main())
