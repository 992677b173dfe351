"""`python -m spacecraft_sim ...`: the offline command (see cli.py)."""
import sys

from spacecraft_sim.cli import main

sys.exit(main())
