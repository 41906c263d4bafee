"""What every ``skicarve`` command shares: the parser, numbers and ranges from the
command line, output paths checked before any computation, atomic writes,
progress, and the exit codes.

Exit codes: 0 ok, 2 bad input, 3 not converged, 4 no carved turn, 5 partial
result (a sweep that stopped early), 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import stat
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import overload

from .._errors import InputError, bound, clip, short

EXIT_OK, EXIT_INPUT, EXIT_NOT_CONVERGED, EXIT_NO_TURN, EXIT_PARTIAL = 0, 2, 3, 4, 5
EXIT_INTERRUPTED = 130

#: Largest sweep (traverse angles for ``turn`` and ``limit``, traverse angles x speeds for
#: ``diagram``) a command runs without ``--force``. At 2-20 ms per cell that is 3-30 min.
MAX_CELLS = 100_000
#: Largest sweep even with ``--force`` (the rows are held in memory).
MAX_CELLS_FORCED = 10_000_000


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2; an unknown option is reported by
    the subcommand it was given to (``see skicarve solve --help``), with the nearest
    option of that command where one is close. No abbreviations: ``--edging`` is not
    ``--edging-angle`` (a prefix that names one flag today names two tomorrow)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(EXIT_INPUT, f"skicarve: error: {clip(message)} (see {self.prog} --help)\n")

    def _get_value(self, action, arg_string):
        # a number that overflows: the message gives the flag's range (from its help)
        if action.type is number and overflows(arg_string):
            rng = as_interval(help_range(action))
            raise argparse.ArgumentError(
                action,
                f"{clip(arg_string, 40)} overflows a float (magnitude above 1.8e308)"
                + (f"; expected {rng}" if rng else "; expected a finite number"),
            )
        return super()._get_value(action, arg_string)

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        self._top_level_after_command(sys.argv[1:] if args is None else list(args))
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            owner = self._command_parser(ns)
            hint = self._top_level_hint(owner, extras) or owner._nearest_option(extras)
            owner.error(f"unrecognized arguments: {' '.join(extras)}{hint}")
        return ns

    def _top_level_after_command(self, argv: list[str]) -> None:
        """The hint of :meth:`_top_level_hint` before any other error of the command (a
        missing required option would hide it): a top-level flag among the command's."""
        owner: argparse.ArgumentParser = self
        for i, tok in enumerate(argv):
            if tok == "--":
                return
            subs = [a for a in owner._actions if isinstance(a, argparse._SubParsersAction)]
            if not tok.startswith("-") and subs and tok in subs[0].choices:
                owner = subs[0].choices[tok]
            elif owner is not self and self._top_level_hint(owner, argv[i : i + 1]):
                owner.error(f"unrecognized arguments: {tok}{self._top_level_hint(owner, [tok])}")

    def _top_level_hint(self, owner: argparse.ArgumentParser, extras: Sequence[str]) -> str:
        """``"; -v/--verbose goes before the command: skicarve -v solve ..."`` when an
        unknown option of a subcommand is one of this (top-level) parser's."""
        if owner is self:
            return ""
        for tok in (t.split("=", 1)[0] for t in extras):
            for act in self._actions:
                if tok in act.option_strings and not isinstance(act, argparse._HelpAction):
                    words = owner.prog.split()
                    rest = [] if isinstance(act, argparse._VersionAction) else [*words[1:], "..."]
                    example = " ".join([words[0], tok, *rest])
                    return f"; {'/'.join(act.option_strings)} goes before the command: {example}"
        return ""

    def _command_parser(self, ns) -> argparse.ArgumentParser:
        """The (sub)command parser that ``ns`` was parsed by: the innermost chosen one."""
        for act in self._actions:
            if isinstance(act, argparse._SubParsersAction):
                sub = act.choices.get(getattr(ns, act.dest, None) or "")
                if sub is not None:
                    return sub._command_parser(ns) if isinstance(sub, Parser) else sub
        return self

    def _nearest_option(self, extras: Sequence[str]) -> str:
        """``"; did you mean --x?"`` for the first unknown option near one of this parser's."""
        import difflib

        known = [o for act in self._actions for o in act.option_strings if o.startswith("--")]
        for tok in extras:
            if tok.startswith("--"):
                near = difflib.get_close_matches(tok.split("=", 1)[0], known, n=1, cutoff=0.7)
                if near:
                    return f"; did you mean {near[0]}?"
        return ""


# ------------------------------------------------------------------------ numbers
_NUMBER = re.compile(r"-(\d|\.\d|inf|nan|infinity)", re.IGNORECASE)


def fix_negative_numbers(argv: Sequence[str], value_options: set[str]) -> list[str]:
    """Join ``--k -1e7`` into ``--k=-1e7`` so that argparse does not read a negative
    number in e-notation (or ``-inf``, ``-10:20:5``) as an option."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if _NUMBER.match(tok) and prev.startswith("-") and "=" not in prev and prev in value_options:
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string (of the parser and its subcommands) that takes a value."""
    found: set[str] = set()
    stack = [parser]
    while stack:
        p = stack.pop()
        for act in p._actions:
            if isinstance(act, argparse._SubParsersAction):
                stack.extend(act.choices.values())
            elif act.option_strings and act.nargs != 0:
                found.update(act.option_strings)
    return found


#: The words ``float()`` reads as infinite; any other literal that reads as inf overflowed.
_INF_WORD = re.compile(r"[+-]?(inf|infinity)", re.IGNORECASE)
#: A flag's range as its help text gives it: an interval, ``(0, 300]`` or ``[k, 1e6 k]``, or
#: ``0 to 60`` / ``F1 to 1e5``, with a trailing ``, or inf`` where inf is allowed; and its unit,
#: the first ``[...]`` without a comma.
_NUM = r"-?\d[\d.]*(?:e[+-]?\d+)?"
_HELP_RANGE = re.compile(
    rf"(?:[(\[]\s*(?:{_NUM}|[A-Za-z]\w*)\s*,\s*{_NUM}(?:\s*[A-Za-z]\w*)?\s*[)\]]"
    rf"|(?<![\w.-])(?:{_NUM}|[A-Za-z]\w*)\s+to\s+{_NUM}(?![\w.]))(,?\s*or inf)?"
)
_HELP_UNIT = re.compile(r"\[([^\],]+)\]")


def overflows(text: str) -> bool:
    """Whether the numeric literal ``text`` is finite as written but too large for a
    float (``1e400``), which ``float()`` would silently read as inf."""
    try:
        v = float(text)
    except ValueError:
        return False
    return math.isinf(v) and not _INF_WORD.fullmatch(text.strip())


#: Why a number with Python's digit-group underscores is refused.
UNDERSCORE = "digit-group underscores are not read (write 1000, not 1_000)"


def plain_float(text: str) -> float:
    """``float(text)``, but a ``ValueError`` for digit-group underscores (``1_000``), which
    ``float()`` accepts and no other tool a user pipes numbers from writes."""
    if "_" in text:
        raise ValueError(UNDERSCORE)
    return float(text)


def plain_int(text: str) -> int:
    """``int(text)`` without digit-group underscores (:func:`plain_float`)."""
    if "_" in text:
        raise ValueError(UNDERSCORE)
    return int(text)


def integer(text: str) -> int:
    """An argparse type: a whole number, without digit-group underscores (range checks
    come later, naming the flag)."""
    try:
        return plain_int(text)
    except ValueError:
        why = f"; {UNDERSCORE}" if "_" in text else ""
        raise argparse.ArgumentTypeError(f"expected a whole number, got {short(text, 40)}{why}") from None


def number(text: str) -> float:
    """An argparse type: a float (range checks come later, naming the flag). A literal
    that overflows (``1e400``) is refused here: only the word ``inf`` is infinite
    (:meth:`Parser._get_value` adds the flag's range to the message); so are digit-group
    underscores (``1_000``, :func:`plain_float`)."""
    try:
        v = plain_float(text)
    except ValueError:
        why = f"; {UNDERSCORE}" if "_" in text else ""
        raise argparse.ArgumentTypeError(f"expected a number, got {short(text, 40)}{why}") from None
    if overflows(text):
        raise argparse.ArgumentTypeError(f"{clip(text, 40)} overflows a float (magnitude above 1.8e308)")
    return v


def help_range(action: argparse.Action) -> str | None:
    """The range in a flag's help text (``(0, 300]``, ``0 to 60``), or None."""
    text = action.help or ""
    m = _HELP_RANGE.search(text)
    if m is None:
        return None
    unit = _HELP_UNIT.search(text[: m.start()])
    tail = m.group(1) or ""
    rng = m.group(0)[: len(m.group(0)) - len(tail)].strip()
    return rng + (f" {unit.group(1)}" if unit else "") + tail


_RANGE_END = re.compile(rf"{_NUM}|[A-Za-z]\w*")


def as_interval(rng: str | None) -> str | None:
    """A range from a flag's help (:func:`help_range`) written as :func:`check_range` writes
    it in its errors: ``0 to 60 deg`` as ``[0, 60] deg``, ``100000`` as ``1e5``.

    Examples
    --------
    >>> as_interval("100000 to 1e+10 N/m³"), as_interval("(0, 300] kg"), as_interval("F1 to 1e5 N")
    ('[1e5, 1e10] N/m³', '(0, 300] kg', '[F1, 1e5] N')
    """
    if rng is None:
        return None

    def end(m: re.Match) -> str:
        try:
            return bound(float(m.group(0)))
        except ValueError:  # a name (F1, k)
            return m.group(0)

    m = re.match(rf"({_NUM}|[A-Za-z]\w*)\s+to\s+({_NUM})(.*)$", rng)
    if m:
        rng = f"[{m.group(1)}, {m.group(2)}]{m.group(3)}"
    close = max(rng.find("]"), rng.find(")"))
    return _RANGE_END.sub(end, rng[: close + 1]) + rng[close + 1 :]


def check_range(
    flag: str,
    v: float | None,
    lo: float,
    hi: float,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float | None:
    """``v`` if finite and in the interval (None passes), else InputError naming ``flag``."""
    if v is None:
        return None
    rng = f"{'(' if lo_open else '['}{bound(lo)}, {bound(hi)}{')' if hi_open else ']'} {unit}".rstrip()
    if not math.isfinite(v):
        raise InputError(flag, f"expected a finite number in {rng}, got {v}")
    if (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi):
        raise InputError(flag, f"expected {rng}, got {fmt_num(v)}")
    return v


def fmt_num(v: float, spec: str = "g") -> str:
    """``format(v, spec)`` without a negative zero ("-0", "-0.0")."""
    s = format(v, spec)
    if s.startswith("-") and not any(c in "123456789" for c in s.split("e")[0]):
        s = s[1:]
    return s


@dataclass(frozen=True)
class Span:
    """``start:stop:step`` (inclusive) or one value, as parsed by :func:`parse_span`."""

    start: float
    step: float
    n: int

    def values(self) -> list[float]:
        return [self.start + i * self.step for i in range(self.n)]


def parse_span(flag: str, text: str, lo: float, hi: float, unit: str) -> Span:
    """One value, or ``start:stop:step`` with step > 0 that lands on stop (inclusive)."""
    what = f"a value or START:STOP:STEP in {unit}"
    parts = text.split(":")
    try:
        nums = [plain_float(p) for p in parts]
    except ValueError:
        why = f"; {UNDERSCORE}" if "_" in text else ""
        raise InputError(flag, f"expected {what}, got {short(text, 40)}{why}") from None
    if len(nums) not in (1, 3):
        raise InputError(flag, f"expected {what}, got {short(text, 40)}")
    if not all(math.isfinite(v) for v in nums):
        raise InputError(flag, f"expected finite numbers ({what}), got {short(text, 40)}")
    for v in nums[:2]:
        check_range(flag, v, lo, hi, unit)
    if len(nums) == 1:
        return Span(nums[0], 0.0, 1)
    a, b, step = nums
    if step <= 0:
        raise InputError(flag, f"STEP must be > 0, got {fmt_num(step)} in {short(text, 40)}")
    if b < a:
        raise InputError(flag, f"STOP must be >= START, got {short(text, 40)}")
    nf = (b - a) / step
    if nf + 1 > MAX_CELLS_FORCED:
        return Span(a, step, int(min(nf + 1, 1e18)))  # refused by check_cells
    n = round(nf)
    if abs(nf - n) > 1e-9 * max(1.0, nf):
        last = a + math.floor(nf) * step
        raise InputError(
            flag,
            f"STEP {fmt_num(step)} does not reach STOP {fmt_num(b)} from "
            f"{fmt_num(a)} (the last value would be {fmt_num(last, '.6g')}); "
            "give a STEP that divides STOP - START",
        )
    return Span(a, (b - a) / n if n else 0.0, n + 1)


def check_cells(flag: str, n: int, force: bool, what: str) -> None:
    """Refuse a sweep of more than MAX_CELLS cells (unless ``force``), or of more than
    MAX_CELLS_FORCED in any case, before it starts."""
    if n > MAX_CELLS_FORCED:
        raise InputError(
            flag, f"{n:,} {what} exceed the most skicarve runs ({MAX_CELLS_FORCED:,}, even with --force)"
        )
    if n > MAX_CELLS and not force:
        raise InputError(
            flag,
            f"{n:,} {what} exceed the maximum {MAX_CELLS:,}; use a larger step, or --force to run it anyway",
        )


# ------------------------------------------------------------------ output paths
def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


@overload
def check_output(
    flag: str,
    path: str | os.PathLike,
    *,
    inputs: Sequence[tuple[str, str | os.PathLike | None]] = (),
    suffixes: Sequence[str] | None = None,
    folder: bool = False,
) -> Path: ...
@overload
def check_output(
    flag: str,
    path: None,
    *,
    inputs: Sequence[tuple[str, str | os.PathLike | None]] = (),
    suffixes: Sequence[str] | None = None,
    folder: bool = False,
) -> None: ...
@overload
def check_output(
    flag: str,
    path: str | os.PathLike | None,
    *,
    inputs: Sequence[tuple[str, str | os.PathLike | None]] = (),
    suffixes: Sequence[str] | None = None,
    folder: bool = False,
) -> Path | None: ...
def check_output(
    flag: str,
    path: str | os.PathLike | None,
    *,
    inputs: Sequence[tuple[str, str | os.PathLike | None]] = (),
    suffixes: Sequence[str] | None = None,
    folder: bool = False,
) -> Path | None:
    """Check that ``path`` can be written, before anything is computed.

    A file must not be a folder, nor one of the ``inputs`` (``(flag, path)`` pairs); its
    folder must exist and be writable (a missing folder is an error, never created).
    With ``folder=True`` the path is an output folder: an existing folder, or a new
    one in an existing, writable parent. Returns the path (None passes).
    """
    if path is None:
        return None
    text = os.fspath(path)
    if not text.strip():
        raise InputError(flag, "empty path; give a file name")
    p = Path(text)
    if suffixes is not None and not folder and p.suffix.lower() not in suffixes:
        raise InputError(flag, f"expected a {', '.join(suffixes)} file, got {short(text, 80)}")
    if folder:
        if p.exists() and not p.is_dir():
            raise InputError(flag, f"{short(text, 80)} exists and is not a folder")
        probe_dir = p if p.is_dir() else p.parent
    else:
        if p.is_dir():
            raise InputError(flag, f"{short(text, 80)} is a folder; give a file name")
        probe_dir = p.parent
        if p.exists() and not os.access(p, os.W_OK):
            raise InputError(flag, f"{short(text, 80)} is not writable")
    if not probe_dir.exists():
        raise InputError(flag, f"the folder {short(str(probe_dir), 80)} does not exist")
    if not probe_dir.is_dir():
        raise InputError(flag, f"{short(str(probe_dir), 80)} is not a folder")
    if not (p.exists() and not p.is_file() and not folder):  # devices (/dev/null) are written as they are
        import tempfile  # (here: ~5 ms of start-up a command that writes nothing never needs)

        try:
            fd, tmp = tempfile.mkstemp(dir=probe_dir, prefix=".skicarve-probe-")
            os.close(fd)
            os.unlink(tmp)
        except OSError as exc:
            raise InputError(
                flag, f"cannot write in {short(str(probe_dir), 80)}: {exc.strerror or exc}"
            ) from None
    for in_flag, in_path in inputs:
        if in_path is not None and _same_file(p, Path(in_path)):
            raise InputError(
                flag, f"{short(text, 80)} is also the input {in_flag}; choose another output name"
            )
    return p


def distinct_outputs(*pairs: tuple[str, Path | None]) -> None:
    """Two output flags must not name the same file."""
    seen: dict[str, str] = {}
    for flag, p in pairs:
        if p is None:
            continue
        key = os.path.realpath(p)
        if key in seen:
            raise InputError(flag, f"{short(str(p), 80)} is also the output of {seen[key]}")
        seen[key] = flag


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path in ``path``'s folder; renamed to ``path`` when the block ends
    normally, removed otherwise, so a crash or Ctrl-C never leaves half a file.

    Devices and pipes (``/dev/null``, ``/dev/stdout``) are written directly.
    """
    path = Path(path)
    if path.exists() and not path.is_file():
        yield path
        return
    import tempfile

    target = Path(os.path.realpath(path))
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=f".part{target.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        mode = stat.S_IMODE(target.stat().st_mode) if target.exists() else 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_csv(
    path: Path, header: Sequence[str], rows: Sequence[Sequence], *, comment: str | None = None
) -> None:
    """Write a CSV atomically; ``comment`` is a trailing ``# ...`` line (e.g. partial)."""
    import csv

    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        wr = csv.writer(fh)
        wr.writerow(list(header))
        wr.writerows(rows)
        if comment:
            fh.write(f"# {clip(comment, 500)}\n")


def write_dict_rows(
    path: Path,
    rows: list[dict],
    *,
    comment: str | None = None,
    empty_header: Sequence[str] = ("traverse_deg",),
) -> None:
    """One CSV row per dict (header from the first), values formatted by :func:`cell`."""
    header = list(rows[0]) if rows else list(empty_header)
    write_csv(path, header, [[cell(r.get(k)) for k in header] for r in rows], comment=comment)


def cell(v) -> str:
    """A CSV cell: '' for None/NaN, no negative zero, bools as True/False."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return "" if not math.isfinite(v) else fmt_num(v, ".10g")
    return str(v)


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    """``fig.savefig`` atomically (the format from ``path``'s suffix)."""
    fmt = path.suffix.lower().lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt)


# ---------------------------------------------------------------------- output
def json_value(v):
    """JSON-safe scalar: None for NaN/inf, no negative zero."""
    if isinstance(v, float):
        if not math.isfinite(v):
            return None
        return v + 0.0
    return v


def fmt(v, unit: str = "", digits: int = 4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{fmt_num(v, f'.{digits}g')} {unit}".rstrip()
    return f"{v} {unit}".rstrip()


def print_table(rows: list[tuple[str, str]], out=None) -> None:
    out = sys.stdout if out is None else out
    width = max(len(r[0]) for r in rows)
    for name, val in rows:
        print(f"  {name:<{width}}  {val}", file=out)


def fmt_moment(v, scale: float, digits: int = 4) -> str:
    """``fmt(v, "N m")``, but 0 where ``|v|`` is at most :data:`ROUNDOFF_MOMENT` times
    ``scale`` [N m] (the load's force times the ski's length): the round-off of a moment
    that is zero by symmetry, e.g. 1e-15 N m in schuss (--json keeps the value)."""
    if isinstance(v, float) and abs(v) <= ROUNDOFF_MOMENT * scale:
        v = 0.0
    return fmt(v, "N m", digits)


#: Share of the load's scale below which :func:`fmt_moment` prints a moment as 0.
ROUNDOFF_MOMENT = 1e-12


def fmt_angle(v, digits: int = 4) -> str:
    """``fmt(v, "deg")``, but 0 where ``|v|`` is at most :data:`ROUNDOFF_ANGLE` [deg]: the
    round-off of an angle that is zero by symmetry, e.g. φ(0) = -1.8e-33 deg of the multiple
    shooting in schuss (--json keeps the value)."""
    if isinstance(v, float) and abs(v) <= ROUNDOFF_ANGLE:
        v = 0.0
    return fmt(v, "deg", digits)


#: Angle [deg] at or below which :func:`fmt_angle` prints 0 (a radian's round-off is
#: ~1e-16; 1e-10 deg leaves every angle a solver resolves).
ROUNDOFF_ANGLE = 1e-10


def stderr_line(text: str) -> None:
    """One line on stderr, at most 240 characters: a longer one keeps its start and, after
    "…", its last clause (after the last "; ", where the messages give their advice)."""
    print(clip_to_advice(text, 240), file=sys.stderr, flush=True)


#: A single computation without a progress bar (``solve``) still running after this many
#: seconds says so on a terminal (:func:`notice_if_slow`).
SLOW_NOTICE_S = 5.0


@contextlib.contextmanager
def notice_if_slow(line: str, after_s: float = SLOW_NOTICE_S) -> Iterator[None]:
    """Say ``line`` once on stderr when the block is still running after ``after_s`` [s]
    and stderr is a terminal: the progress hint of a computation that has no bar (a
    redirected or captured stderr gets nothing, as with the bars)."""
    if not sys.stderr.isatty():
        yield
        return
    timer = threading.Timer(after_s, stderr_line, args=(line,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def clip_to_advice(text: str, limit: int) -> str:
    """``text`` on one line of at most ``limit`` characters: cut in the middle so that its
    last clause (after the last "; ") stays whole where it fits in half the line, else cut
    at the end (:func:`~skicarve._errors.clip`)."""
    text = " ".join(str(text).split())
    _, sep, tail = text.rpartition("; ")
    if len(text) <= limit or not sep or len(tail) > limit // 2:
        return clip(text, limit)
    return text[: limit - len(tail) - 4].rstrip() + " …; " + tail


def progress(args, unit: str) -> Callable[[int, int], None] | None:
    """A progress callback: a ``\\r`` bar on a terminal, plain lines with ``--progress``
    when stderr is not one, nothing with ``--quiet`` or ``--json``."""
    if getattr(args, "quiet", False) or getattr(args, "json", False):
        return None
    if sys.stderr.isatty():

        def bar(i, n):
            w = 30
            done = int(w * i / n)
            print(
                f"\r  [{'#' * done}{'.' * (w - done)}] {i}/{n}",
                end="" if i < n else "\n",
                file=sys.stderr,
                flush=True,
            )

        return bar
    if getattr(args, "progress", False):

        def lines(i, n):
            print(f"  progress: {i}/{n} {unit}", file=sys.stderr, flush=True)

        return lines
    return None


def add_progress_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        action="store_true",
        help="progress lines on stderr even when it is not a terminal (a bar on a terminal is the default)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_force_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help=f"run a sweep of more than {MAX_CELLS:,} cells (at most {MAX_CELLS_FORCED:,})",
    )


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C inside the block (while partial results are written)."""
    import signal

    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
