"""``python -m bid_wbc.cli``: the ``bid-wbc`` command."""
import sys

from . import main

sys.exit(main())
