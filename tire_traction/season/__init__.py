"""A season of runs (``tire-traction season``, docs/season.md): every bag under some paths
found in a stable order (:mod:`.discover`), each scored in a worker as the single-bag
commands score it (:mod:`.work`: replay, calibrate, the tractor level, the field map), on a
local process pool or a Dask ``distributed`` cluster (:mod:`.engine`), results cached per
bag (:mod:`.cache`), summarised per field and per tractor (:mod:`.summary`) and drawn into
one self-contained HTML page (:mod:`.report`).

No ROS import.  SI units inside; the report's tables and plots in the paper's units.
"""
from .cache import ResultCache, cache_key
from .discover import BagEntry, discover
from .engine import run_season
from .summary import season_document, write_csv
from .work import BagTask, score_bag

__all__ = ["BagEntry", "discover", "BagTask", "score_bag", "ResultCache", "cache_key",
           "run_season", "season_document", "write_csv"]
