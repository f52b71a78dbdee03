"""``python -m tire_traction.estimator``: the estimator node (see :mod:`.main`)."""
import sys

from .main import main

sys.exit(main())
