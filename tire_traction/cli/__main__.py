"""``python -m tire_traction.cli SUBCOMMAND ...``: ``tire-traction`` (see :mod:`.main`)."""
import sys

from .main import main

sys.exit(main())
