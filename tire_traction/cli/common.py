"""What the command-line front ends share: ROS argument stripping, the run options of
replay / calibrate / estimate, range-checked numeric options (:class:`Number`), the one
rule for outputs (:class:`Outputs`: check, temporary name, move into place), SIGINT /
SIGTERM handling (:func:`command`), JSON conversion, one-line errors."""
from __future__ import annotations

import argparse
import contextlib
import functools
import math
import os
import shutil
import signal
import stat
import sys
import threading

from ..analysis.runscore import (apply_tractor, jsonable, run_topics, segmentation_config,
                                 tractor_header, tractor_setup)
from ..analysis.runscore import load_node_params
from ..analysis.runscore import load_params as load_model_params
from ..config.node import DEFAULT_ROLLING_RADIUS_M

__all__ = ["strip_ros_args", "parse_trim", "add_run_arguments", "segmentation_config",
           "run_topics", "json_document", "load_node_params", "jsonable", "error", "warn",
           "load_model_params", "given", "vehicle_setup", "vehicle_header", "ArgumentParser",
           "Number", "add_number", "Outputs", "OutputError", "Interrupted", "command",
           "check_interrupted", "plot_formats", "EXIT_SIGINT", "EXIT_SIGTERM"]


def strip_ros_args(argv):
    """Remove ``--ros-args ... [--]`` sections (ROS 2 launch/run conventions)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--ros-args":
            i += 1
            while i < len(argv) and argv[i] != "--":
                i += 1
            i += 1  # skip the closing '--' if present
            continue
        out.append(argv[i])
        i += 1
    return out


#: --trim in seconds [s]: up to a day at each end of a pass
TRIM_S_MAX = 86400.0


def parse_trim(text):
    """``'5'`` or ``'5s'`` -> (5.0 s, 0.0); ``'10%'`` -> (0.0, 0.10 of the pass at each end).
    Seconds in [0, :data:`TRIM_S_MAX`], percentages in [0, 50)."""
    t = str(text).strip()
    try:
        if t.endswith("%"):
            frac = float(t[:-1]) / 100.0
            if not 0 <= frac < 0.5:
                raise ValueError
            return 0.0, frac
        sec = float(t[:-1] if t.endswith("s") else t)
        if not 0 <= sec <= TRIM_S_MAX:
            raise ValueError
        return sec, 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid --trim {text!r}: seconds in [0, {TRIM_S_MAX:g}] (e.g. 5 or 5s) or a "
            "percentage in [0, 50) (e.g. 10%)") from None


def _run_options():
    from ..config import NODE_PARAMETERS
    spec = NODE_PARAMETERS["rolling_radius_m"]            # the node's range
    lo, hi = spec.min_value, spec.max_value
    return {"rolling_radius": Number(float, lo, hi, unit="m"),
            "windows": Number(int, 2, 10000),
            "force_threshold": Number(float, 0.0, 1e7, unit="N"),
            "min_speed": Number(float, 0.0, 100.0, unit="m/s")}


def add_run_arguments(ap, segmentation: bool = True) -> None:
    """The options that say how a run is read (topics, namespace, joints, rolling radius)
    and, with ``segmentation``, cut into passes (n_i, trim, thresholds); every numeric one
    range-checked by its :class:`Number`."""
    opts = _run_options()
    ap.add_argument("--wheel-topic", default=None,
                    help="JointState [rad/s] or TwistStamped [m/s] (default: wheel_speed_topic "
                         "of --params, else wheel_speed; resolved in --namespace)")
    ap.add_argument("--ground-speed-topic", default=None,
                    help="TwistStamped or Odometry [m/s] (body frame), or "
                         "TwistWithCovarianceStamped (GNSS, ENU: sqrt(x^2 + y^2)) (default: "
                         "ground_speed_topic of --params, else ground_speed)")
    ap.add_argument("--force-topic", default=None,
                    help="WrenchStamped force.x [N] (default: drawbar_force_topic of --params, "
                         "else drawbar_force)")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="namespace of the relative topic names (default: none, i.e. '/')")
    ap.add_argument("--joint", default=None, metavar="NAME[,NAME]",
                    help="JointState joint(s) of the driven wheel(s); their mean speed is "
                         "used (default: wheel_joint of --params, else every joint, whose "
                         "speeds must agree within 1 %%)")
    add_number(ap, "--rolling-radius", type=opts["rolling_radius"], default=None, metavar="M",
               help="rolling radius r in s = 1 - v/(omega r) [m] (default: "
                    f"rolling_radius_m of --params, else {DEFAULT_ROLLING_RADIUS_M:g})")
    if not segmentation:
        return
    add_number(ap, "--windows", type=opts["windows"], default=9, metavar="N",
               help="measurements per pass, n_i (default 9)")
    ap.add_argument("--trim", type=parse_trim, default=(5.0, 0.0), metavar="S|P%",
                    help="cut at both ends of each pass: seconds (default 5) or a percentage "
                         f"of the pass (e.g. 10%%); seconds in [0, {TRIM_S_MAX:g}], "
                         "percentages in [0, 50)")
    add_number(ap, "--force-threshold", type=opts["force_threshold"], default=500.0,
               metavar="N",
               help="plough working at or above this drawbar force [N] (default 500)")
    add_number(ap, "--min-speed", type=opts["min_speed"], default=0.2, metavar="M/S",
               help="tractor moving at or above this ground speed [m/s] (default 0.2)")




def json_document(name: str, body: dict) -> dict:
    """The JSON document ``name`` (docs/json.md): ``schema_version`` (from the schema
    ``tire_traction/schemas/<name>.schema.json``) first, then ``body``, made JSON-able
    (:func:`jsonable`: NaN and inf as null)."""
    from ..schemas import stamp
    return jsonable(stamp(name, body))


def error(prog: str, msg, warnings=()) -> int:
    """Print the warnings that explain an error, then ``prog: error: msg``; return 2."""
    for w in warnings:
        warn(prog, w)
    print(f"{prog}: error: {msg}", file=sys.stderr)
    return 2


def warn(prog: str, msg) -> None:
    print(f"{prog}: warning: {msg}", file=sys.stderr)


# ----------------------------------------------------------------------------- tractor level
def given(argv, option) -> bool:
    """Whether ``option`` is on the command line ``argv`` (``--opt V`` or ``--opt=V``)."""
    return any(a == option or a.startswith(option + '=') for a in argv)


def vehicle_setup(args, argv):
    """The tractor level of ``--params`` (docs/tractor.md;
    :func:`tire_traction.analysis.runscore.tractor_setup`): ``None`` for the single-wheel
    case, else a dict with the validated vehicle parameters ``vehicle``, the rear ``joints``,
    the driven axles' ``power_joints``, the rear ``rolling_radius_m``; sets ``args.joint``
    and ``args.rolling_radius`` unless given on the command line.  ParameterError for bad
    vehicle parameters."""
    setup = tractor_setup(args.params)
    apply_tractor(args, setup, [o for o in ('--joint', '--rolling-radius') if given(argv, o)])
    return setup


def vehicle_header(setup, params_path):
    """The report's first line at the tractor level."""
    return tractor_header(setup, params_path)


# ----------------------------------------------------------------------------- numeric options
class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with a one-line error (``PROG: error: ... (see --help)``, exit 2)
    instead of the usage block and the error."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


class Number:
    """An argparse ``type=`` for a numeric option: ``kind`` (int or float), finite, within
    ``lo`` .. ``hi`` (None: unbounded on that side; ``lo_open`` / ``hi_open``: the bound
    itself excluded).  A bad value is argparse's one-line error naming the option and the
    range (exit 2); :func:`add_number` puts the same range in the ``--help`` text."""

    def __init__(self, kind=float, lo=None, hi=None, *, lo_open=False, hi_open=False,
                 unit=""):
        self.kind, self.lo, self.hi = kind, lo, hi
        self.lo_open, self.hi_open, self.unit = lo_open, hi_open, unit

    def describe(self) -> str:
        """The range as text, e.g. ``a number in (0, 1]`` or ``an integer >= 0``."""
        what = "an integer" if self.kind is int else "a finite number"
        if self.lo is not None and self.hi is not None:
            rng = (f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                   f"{')' if self.hi_open else ']'}")
        elif self.lo is not None:
            rng = f"{'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            rng = f"{'<' if self.hi_open else '<='} {self.hi:g}"
        else:
            rng = ""
        return " ".join(x for x in (what, rng, self.unit) if x)

    def inside(self, x) -> bool:
        if isinstance(x, float) and not math.isfinite(x):
            return False
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        return not (self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)))

    def __call__(self, text):
        try:
            x = int(str(text).strip(), 10) if self.kind is int else float(text)
        except (TypeError, ValueError):
            x = None
        if x is None or not self.inside(x):
            raise argparse.ArgumentTypeError(f"{text!r} is not {self.describe()}")
        return x


def add_number(ap, *flags, type: Number, help: str, **kw):
    """``ap.add_argument(*flags, type=type, ...)`` with the range appended to ``help``."""
    return ap.add_argument(*flags, type=type, help=f"{help}; {type.describe()}", **kw)


# ----------------------------------------------------------------------------- safe outputs
class OutputError(Exception):
    """An output that cannot or must not be written (one line: the option and the path)."""


class Interrupted(BaseException):
    """SIGINT or SIGTERM during a command (``signum``); a BaseException so that no
    ``except Exception`` swallows it on its way to :func:`command`."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


#: files a rosbag2 directory holds (what ``--force`` may replace at a directory output)
_BAG_FILE_SUFFIXES = (".mcap", ".db3", ".zstd", ".lz4", ".yaml", "-wal", "-shm", ".tmp")


def plot_formats() -> dict:
    """matplotlib's writable formats {extension: description} (Agg canvas)."""
    from matplotlib.backend_bases import FigureCanvasBase
    return dict(FigureCanvasBase.get_supported_filetypes())


class _Out:
    __slots__ = ("option", "path", "kind", "plot", "tmp", "container", "special", "created",
                 "parents")

    def __init__(self, option, path, kind, plot=False):
        self.option, self.path, self.kind, self.plot = option, str(path), kind, plot
        self.tmp = self.container = None
        self.special = self.created = False
        self.parents = []          # directories a fresh output created above itself


def _plot_ext(path) -> str:
    """The plot format of ``path``: its extension, else matplotlib's default (png)."""
    return os.path.splitext(str(path))[1].lower().lstrip(".") or "png"


def _real(p) -> str:
    return os.path.realpath(os.path.abspath(p))


def _inside(a: str, b: str) -> bool:
    """Whether real path ``a`` lies inside directory ``b`` (both real, absolute)."""
    return a != b and a.startswith(b.rstrip(os.sep) + os.sep)


class Outputs:
    """Every output of one command call, written by one rule (docs/faults.md, "Outputs"):

    1. :meth:`check` (pure, touches nothing): an output may not be an input (same path, same
       file, inside or around an input directory), another output of the call, a symbolic
       link, an existing path without ``force``, a directory where a file goes (or a file or
       a non-bag directory where a bag directory goes), in a missing or unwritable
       directory, or a plot of a format matplotlib cannot write;
    2. :meth:`reserve`: a temporary name beside each output (``.NAME.tmp-XXXXXXXX``), so an
       unwritable place fails before any computing;
    3. the command writes to :meth:`path` / :meth:`open` (an OSError, e.g. ENOSPC on write or
       close, becomes :class:`OutputError`);
    4. :meth:`commit` moves every output into place (``os.replace``; a replaced directory is
       removed only after the new one is in place); anything else (an error, an exception,
       SIGINT / SIGTERM) goes through :meth:`discard`: the temporary names are removed and
       what was there is left.

    A character device or FIFO (``/dev/null``, ``/dev/stdout``, ``/dev/full``) is not
    replaced: its content is written to a private temporary file and copied to it at
    :meth:`commit` (so an ENOSPC is seen even where matplotlib would not report it); it
    needs no ``force``.  ``inputs``: {label (``BAG``,
    ``--params``): path or None}.
    """

    def __init__(self, force: bool = False, inputs=None):
        self.force = force
        self.inputs = {k: str(v) for k, v in (inputs or {}).items() if v}
        self._outs: list = []
        self._done = False

    # -- declaring
    def file(self, option: str, path, plot: bool = False) -> None:
        """A file output (``plot``: a matplotlib figure; its extension picks the format)."""
        if path:
            self._outs.append(_Out(option, path, "file", plot))

    def directory(self, option: str, path, fresh: bool = False) -> None:
        """A directory output: a rosbag2 directory (written under a temporary name, moved
        into place), or with ``fresh`` a directory that must not exist, created in place
        and removed again unless the call ends normally (the demo's run directory)."""
        if path:
            self._outs.append(_Out(option, path, "fresh" if fresh else "dir"))

    def _get(self, option) -> _Out:
        return next(o for o in self._outs if o.option == option)

    def __contains__(self, option) -> bool:
        return any(o.option == option for o in self._outs)

    # -- 1. checking
    def check(self) -> None:
        """Raise :class:`OutputError` for the first output that must not be written."""
        real_in = {k: _real(v) for k, v in self.inputs.items()}
        seen = {}
        for o in self._outs:
            p, opt = o.path, o.option
            rp = _real(p)
            if os.path.islink(p):
                raise OutputError(f"{opt} {p} is a symbolic link (to {os.readlink(p)}): give "
                                  "the real path (an output replaces its path atomically, "
                                  "which would replace the link, not its target)")
            for label, ip in self.inputs.items():
                ri = real_in[label]
                same = rp == ri or (os.path.exists(p) and os.path.exists(ip)
                                    and os.path.samefile(p, ip))
                if same:
                    raise OutputError(f"{opt} {p} is the input {label} {ip}: an output never "
                                      "replaces an input")
                if _inside(rp, ri):
                    raise OutputError(f"{opt} {p} is inside the input {label} {ip}: outputs "
                                      "go elsewhere")
                if _inside(ri, rp):
                    raise OutputError(f"{opt} {p} contains the input {label} {ip}: refused")
            for other, orp in seen.items():
                if orp == rp:
                    raise OutputError(f"{other} and {opt} must be different files (both "
                                      f"{p})")
                if _inside(rp, orp) or _inside(orp, rp):
                    raise OutputError(f"{other} and {opt} overlap ({p}): give each "
                                      "output its own place")
            seen[opt] = rp
            self._check_one(o)

    def _check_one(self, o: _Out) -> None:
        p, opt = o.path, o.option
        if os.path.exists(p):
            st = os.stat(p)
            if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
                if o.kind != "file":
                    raise OutputError(f"{opt} {p} is not a directory")
                o.special = True          # a device or FIFO: written in place
            elif o.kind == "fresh":
                raise OutputError(f"{opt} {p} exists (never overwritten: give a new path)")
            elif not self.force:
                raise OutputError(f"{opt} {p} exists (use --force to replace it)")
            elif o.kind == "file" and os.path.isdir(p):
                raise OutputError(f"{opt} {p} is a directory (a file is written here)")
            elif o.kind == "dir" and not os.path.isdir(p):
                raise OutputError(f"{opt} {p} is a file (a rosbag2 directory is written here)")
            elif o.kind == "dir" and not _is_bag_dir(p):
                raise OutputError(f"{opt} {p} is a directory that is not a rosbag2 bag: not "
                                  "replaced (remove it yourself or give another path)")
        if not o.special:
            d = os.path.dirname(os.path.abspath(p))
            if o.kind == "fresh":           # created with its parents: the nearest one
                while not os.path.exists(d) and os.path.dirname(d) != d:
                    d = os.path.dirname(d)
            if not os.path.isdir(d):
                raise OutputError(f"{opt} {p}: directory {d} does not exist")
            if not os.access(d, os.W_OK | os.X_OK):
                raise OutputError(f"{opt} {p}: directory {d} is not writable")
        if o.plot:
            ext = _plot_ext(p)
            formats = plot_formats()
            if ext not in formats:
                raise OutputError(f"{opt} {p}: unsupported plot format '.{ext}' (matplotlib "
                                  f"writes {', '.join(sorted(formats))})")

    # -- 2. reserving
    def reserve(self) -> None:
        """Create the temporary names (OutputError if the place is not writable)."""
        for o in self._outs:
            if o.tmp is not None:
                continue
            with _critical():          # a name created is a name recorded (and removed)
                self._reserve_one(o)

    @staticmethod
    def _reserve_one(o: _Out) -> None:
        import secrets
        import tempfile
        d, name = os.path.split(os.path.abspath(o.path))
        try:
            stem, ext = os.path.splitext(name)
            if o.plot:        # matplotlib appends ".png" to a name without extension
                ext = "." + _plot_ext(name)
            if o.special:
                fd, o.tmp = tempfile.mkstemp(prefix="tire_traction-", suffix=ext)
                os.close(fd)
                return
            if o.kind == "fresh":
                up = d
                while not os.path.exists(up):
                    o.parents.append(up)
                    up = os.path.dirname(up)
                os.makedirs(o.path)
                o.created, o.tmp = True, o.path
                return
            if o.kind == "dir":
                o.container = tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=d)
                o.tmp = os.path.join(o.container, name)
                return
            for _ in range(100):
                tmp = os.path.join(d, f".{stem}.tmp-{secrets.token_hex(4)}{ext}")
                try:
                    os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
                except FileExistsError:
                    continue
                o.tmp = tmp
                break
        except OSError as exc:
            raise OutputError(f"{o.option} {o.path}: cannot write in {d}: "
                              f"{exc.strerror or exc}") from None

    def prepare(self) -> "Outputs":
        """:meth:`check` then :meth:`reserve`."""
        self.check()
        self.reserve()
        return self

    # -- 3. writing
    def path(self, option: str) -> str:
        """Where the command writes ``option`` now (a temporary name)."""
        o = self._get(option)
        if o.tmp is None:
            self.reserve()
        return o.tmp

    def final(self, option: str) -> str:
        return self._get(option).path

    @contextlib.contextmanager
    def writing(self, option: str):
        """``with outs.writing('--plot') as p: fig.savefig(p)``: an OSError while writing
        becomes OutputError naming the option and the final path."""
        o = self._get(option)
        try:
            yield self.path(option)
        except OSError as exc:
            raise OutputError(f"{o.option} {o.path}: cannot write: "
                              f"{exc.strerror or exc}") from None

    @contextlib.contextmanager
    def open(self, option: str, mode: str = "w", **kw):
        """An open file for ``option`` (closed, and a close error caught, on exit)."""
        with self.writing(option) as p:
            with open(p, mode, **kw) as fh:
                yield fh

    def write_text(self, option: str, text: str) -> None:
        with self.open(option, "w") as fh:
            fh.write(text)

    # -- 4. committing / discarding
    def commit(self) -> None:
        """Move every output into place (SIGINT / SIGTERM held back meanwhile)."""
        check_interrupted()
        with _critical():              # devices first: their write may fail (ENOSPC)
            for o in sorted(self._outs, key=lambda o: not o.special):
                try:
                    self._commit_one(o)
                except OSError as exc:
                    raise OutputError(f"{o.option} {o.path}: cannot move into place: "
                                      f"{exc.strerror or exc}") from None
            self._done = True

    @staticmethod
    def _commit_one(o: _Out) -> None:
        if o.special and o.tmp is not None:
            with open(o.tmp, "rb") as src, open(o.path, "wb") as dst:
                shutil.copyfileobj(src, dst)
            os.unlink(o.tmp)
        if o.special or o.kind == "fresh" or o.tmp is None:
            o.tmp = None
            return
        if o.kind == "file":
            os.replace(o.tmp, o.path)
            o.tmp = None
            return
        old = None
        if os.path.lexists(o.path):
            old = os.path.join(o.container, ".replaced")
            os.rename(o.path, old)
        try:
            os.rename(o.tmp, o.path)
        except OSError:
            if old is not None:
                os.rename(old, o.path)
            raise
        o.tmp = None
        shutil.rmtree(o.container, ignore_errors=True)
        o.container = None

    def discard(self) -> None:
        """Remove every temporary name (and a fresh directory this call created)."""
        with _critical():
            self._discard()

    def _discard(self) -> None:
        for o in self._outs:
            if o.kind == "fresh":
                if o.created and not self._done:
                    shutil.rmtree(o.path, ignore_errors=True)
                    for up in o.parents:           # innermost first, only if empty
                        with contextlib.suppress(OSError):
                            os.rmdir(up)
                    o.created = False
            elif o.container is not None:
                shutil.rmtree(o.container, ignore_errors=True)
                o.container = None
            elif o.tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(o.tmp)
            o.tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


def _is_bag_dir(path, depth: int = 3) -> bool:
    """An empty directory, or one holding only rosbag2 files and directories of bags (a
    season, ``make-bag --kind season``): what ``--force`` may replace."""
    try:
        entries = list(os.scandir(path))
    except OSError:
        return False
    return all((e.is_file(follow_symlinks=False) and e.name.endswith(_BAG_FILE_SUFFIXES))
               or (depth > 0 and e.is_dir(follow_symlinks=False)
                   and _is_bag_dir(e.path, depth - 1))
               for e in entries)


# ----------------------------------------------------------------------------- interrupts
#: exit status of a command stopped by a signal: 128 + the signal number (the shell's)
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM
_depth = [0]
#: the signals received during the outermost command (a handler's exception can be lost:
#: one raised while CPython compiles a module's source is swallowed by the compiler)
_received: list = []


def _compiling(frame) -> bool:
    """Whether ``frame`` is an import's (CPython compiling a module's source)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


_state = {"raised": False, "timer": None, "defer": False}


def _raise_for(signum):
    _state["raised"] = True
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Interrupted(signum)


@contextlib.contextmanager
def _critical():
    """A section no signal interrupts (creating and recording a temporary name, moving the
    outputs into place, removing the temporary names): a signal that comes meanwhile is
    raised at its end."""
    prev = _state["defer"]
    _state["defer"] = True
    try:
        yield
    finally:
        _state["defer"] = prev
    if not prev and _received and not _state["raised"]:
        _raise_for(_received[0])


def _raise_interrupted(signum, frame):
    _received.append(signum)
    if _state["raised"] or _state["defer"]:   # unwinding, or in a critical section: later
        return
    if _compiling(frame):         # the exception would be lost: the signal again in 50 ms
        t = threading.Timer(0.05, os.kill, (os.getpid(), signum))
        t.daemon = True
        _state["timer"] = t
        t.start()
        return
    _raise_for(signum)


def check_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal came during this command (also when its
    handler's exception was lost); :meth:`Outputs.commit` calls it before moving anything."""
    if _received:
        raise Interrupted(_received[0])


def command(prog: str):
    """Decorator of a command's ``main(argv) -> int``: SIGINT and SIGTERM raise
    (KeyboardInterrupt, :class:`Interrupted`), so every ``with Outputs()`` removes its
    temporary names on the way out; the outermost command then prints one line and exits
    130 (SIGINT) or 143 (SIGTERM), also when the exception was lost on the way (the signal
    is remembered and nothing is committed after it); an :class:`OutputError` is the
    one-line error, exit 2.  A command run by another (the demo running replay) leaves the
    signals to its caller.  A SIGINT the caller ignores (``nohup``, ``&`` in a script)
    stays ignored."""
    def deco(main):
        @functools.wraps(main)
        def wrapper(argv=None):
            outer = _depth[0] == 0
            old = {}
            if outer and threading.current_thread() is threading.main_thread():
                _received.clear()
                _state.update(raised=False, defer=False)
                old[signal.SIGTERM] = signal.signal(signal.SIGTERM, _raise_interrupted)
                if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                    old[signal.SIGINT] = signal.signal(signal.SIGINT, _raise_interrupted)
            _depth[0] += 1
            try:
                rc = main(argv)
                if outer:
                    check_interrupted()
                return rc
            except OutputError as exc:
                return error(prog, exc)
            except (KeyboardInterrupt, Interrupted) as exc:
                if not outer:
                    raise
                signum = _received[0] if _received else getattr(exc, "signum", signal.SIGINT)
                # a KeyboardInterrupt that went through a string exec() (dataclasses build
                # their methods so, e.g. while a module imports) leaves CPython's "unhandled
                # KeyboardInterrupt" flag set, and ``python -m`` then dies by SIGINT (-2)
                # instead of exiting 130: a completed string exec() clears it
                exec("")
                print(f"{prog}: interrupted ({signal.Signals(signum).name}): nothing written "
                      "(earlier outputs kept)", file=sys.stderr)
                return 128 + signum
            finally:
                _depth[0] -= 1
                if outer and _state["timer"] is not None:
                    _state["timer"].cancel()
                    _state["timer"] = None
                for sig, handler in old.items():
                    signal.signal(sig, handler)
        return wrapper
    return deco
