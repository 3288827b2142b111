#!/usr/bin/env python3
"""Plotting back end of `teleop report DIR`: PNG figures and report.md for a run or a sweep directory.

    teleop_report.py DIR [--runs] [--out OUTDIR]

DIR is a RUN directory (master.csv, slave.csv, metrics.json, config.yaml) or a SWEEP directory
(summary.csv plus one run directory per point). Figures go to OUTDIR (default DIR); every file
written is printed, one path per line.

Exit codes (the project-wide contract): 0 success; 1 a needed file is malformed (the message names
the file and line); 2 bad usage or missing input (DIR missing, or neither a run nor a sweep).

Only the standard library, numpy and matplotlib (Agg) are used.
"""

import argparse
import csv
import json
import math
import os
import re
import sys

ENGAGED = 2
STATE_NAMES = {0: "idle", 1: "aligning", 2: "engaged", 3: "fault", 4: "safe"}
DPI = 120
MAX_PLOT_POINTS = 20000  # per line; beyond this the figure only gets slower, not more readable


class UsageError(Exception):
    """Missing input or bad usage: exit 2."""


class MalformedError(Exception):
    """A needed file cannot be parsed: exit 1."""

    def __init__(self, path, line, msg):
        super().__init__("%s, line %s: %s" % (path, line, msg))


# --------------------------------------------------------------------------------------------
# Environment: the `python3` first on PATH may lack matplotlib (e.g. a pyenv interpreter) while
# the Debian one has it; re-run under /usr/bin/python3 then, once.

def ensure_matplotlib():
    try:
        import numpy  # noqa: F401
        import matplotlib
    except ImportError as e:
        alt = "/usr/bin/python3"
        if (os.environ.get("TELEOP_REPORT_REEXEC") != "1" and os.path.exists(alt)
                and os.path.realpath(sys.executable) != os.path.realpath(alt)):
            os.environ["TELEOP_REPORT_REEXEC"] = "1"
            sys.stdout.flush()
            sys.stderr.flush()
            os.execv(alt, [alt, os.path.abspath(__file__)] + sys.argv[1:])
        raise UsageError("%s cannot import %s (install python3-matplotlib: scripts/install-deps.sh)"
                         % (sys.executable, e.name or "matplotlib"))
    matplotlib.use("Agg")


# --------------------------------------------------------------------------------------------
# Small helpers

def fmt(v, unit="", digits=4):
    """A number for tables: 4 significant digits, '—' when absent."""
    if v is None or isinstance(v, bool):
        return "—" if v is None else ("yes" if v else "no")
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "—"
        s = ("%d" % v) if isinstance(v, int) else ("%.*g" % (digits, v))
        return s + (" " + unit if unit else "")
    return str(v)


def pct(v):
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return "%.3g %%" % (100.0 * v)
    return "—"


def get(d, *path, default=None):
    cur = d
    for p in path:
        if not isinstance(cur, dict) or p not in cur or cur[p] is None:
            return default
        cur = cur[p]
    return cur


def num(v):
    """A finite float or None."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def safe_name(s):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_") or "axis"


def md_escape(s):
    return str(s).replace("|", "\\|").replace("\n", " ")


def read_json(path):
    try:
        with open(path, "r", encoding="utf-8") as f:
            obj = json.load(f)
    except json.JSONDecodeError as e:
        raise MalformedError(path, e.lineno, "invalid JSON: %s (column %d)" % (e.msg, e.colno))
    except UnicodeDecodeError as e:
        raise MalformedError(path, "?", "not UTF-8 text: %s" % e)
    if not isinstance(obj, dict):
        raise MalformedError(path, 1, "expected a JSON object at top level")
    return obj


# --------------------------------------------------------------------------------------------
# Node logs

LOG_REQUIRED = ["t_s", "t_mono_s", "state", "x0", "x1", "x2"]


class Log:
    def __init__(self, path, columns, data, dropped_last):
        self.path = path
        self.columns = columns
        self.data = data
        self.dropped_last = dropped_last
        self.index = {c: i for i, c in enumerate(columns)}

    def __len__(self):
        return self.data.shape[0]

    def has(self, name):
        return name in self.index

    def col(self, name):
        import numpy as np
        if name not in self.index:
            return np.full(len(self), np.nan)
        return self.data[:, self.index[name]]


def _parse_row(line, n):
    cells = line.split(",")
    if len(cells) != n:
        return None
    try:
        return [float(c) for c in cells]
    except ValueError:
        return None


def read_log(path):
    """One row per control cycle; an unparsable LAST line (cut by a crash) is dropped."""
    import numpy as np
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise UsageError("cannot read %s: %s" % (path, e.strerror))
    hdr_end = raw.find(b"\n")
    header = (raw if hdr_end < 0 else raw[:hdr_end]).decode("utf-8", "replace").strip()
    if not header:
        raise MalformedError(path, 1, "empty file (expected a header line: %s, ...)" % ",".join(LOG_REQUIRED))
    columns = [c.strip() for c in header.split(",")]
    missing = [c for c in LOG_REQUIRED if c not in columns]
    if missing:
        raise MalformedError(path, 1, "header lacks column(s) %s (expected %s, ...)"
                             % (",".join(missing), ",".join(LOG_REQUIRED)))
    n = len(columns)
    body_start = len(raw) if hdr_end < 0 else hdr_end + 1
    body_end = len(raw)
    while body_end > body_start and raw[body_end - 1:body_end] in (b"\n", b"\r", b" "):
        body_end -= 1
    if body_end <= body_start:
        return Log(path, columns, np.empty((0, n)), False)
    last_start = raw.rfind(b"\n", body_start, body_end) + 1
    last_start = max(last_start, body_start)
    n_lines = raw.count(b"\n", body_start, body_end) + 1
    dropped_last = _parse_row(raw[last_start:body_end].decode("utf-8", "replace").strip(), n) is None
    n_good = n_lines - (1 if dropped_last else 0)
    del raw
    data = None
    if n_good > 0:
        try:
            data = np.loadtxt(path, delimiter=",", skiprows=1, max_rows=n_good, ndmin=2, dtype=float,
                              comments=None, encoding="utf-8")
            if data.shape[1] != n:
                data = None
        except ValueError:
            data = None
        if data is None:
            data = _read_log_slow(path, n, dropped_last)
    else:
        data = np.empty((0, n))
    return Log(path, columns, data, dropped_last)


def _read_log_slow(path, n, dropped_last):
    """Line by line, to name the first bad line (the fast reader only says that one exists)."""
    import numpy as np
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    rows = []
    for i in range(1, len(lines)):
        line = lines[i].strip()
        if not line:
            continue
        r = _parse_row(line, n)
        if r is None:
            if i == len(lines) - 1 and dropped_last:
                break
            raise MalformedError(path, i + 1, "expected %d numeric columns, got %r"
                                 % (n, line[:80] + ("..." if len(line) > 80 else "")))
        rows.append(r)
    return np.array(rows, dtype=float).reshape(-1, n)


# --------------------------------------------------------------------------------------------
# Plot helpers

def decimate(*arrays):
    n = len(arrays[0])
    if n <= MAX_PLOT_POINTS:
        return arrays
    step = int(math.ceil(n / MAX_PLOT_POINTS))
    return tuple(a[::step] for a in arrays)


def spans(t, mask):
    """[(t_start, t_end)] of the runs where mask is true (a run ends at the next sample)."""
    import numpy as np
    if len(t) == 0:
        return []
    m = np.asarray(mask, dtype=bool)
    d = np.diff(m.astype(np.int8))
    starts = list(np.nonzero(d == 1)[0] + 1)
    ends = list(np.nonzero(d == -1)[0] + 1)
    if m[0]:
        starts.insert(0, 0)
    if m[-1]:
        ends.append(len(m) - 1)
    return [(t[s], t[min(e, len(t) - 1)]) for s, e in zip(starts, ends)]


def shade_states(ax, t_s, state_s):
    """Grey where the slave is not engaged, red where it is in fault/safe."""
    import numpy as np
    if len(t_s) == 0:
        return
    st = np.nan_to_num(state_s, nan=-1)
    for mask, color, label in (((st != ENGAGED) & (st != 3) & (st != 4), "0.85", "slave not engaged"),
                               ((st == 3) | (st == 4), "#f4b6b6", "slave fault / safe")):
        sp = spans(t_s, mask)
        if len(sp) > 400:  # flapping: merge neighbours so the figure stays light
            merged = [sp[0]]
            gap = (t_s[-1] - t_s[0]) / 800.0
            for a, b in sp[1:]:
                if a - merged[-1][1] <= gap:
                    merged[-1] = (merged[-1][0], b)
                else:
                    merged.append((a, b))
            sp = merged
        for i, (a, b) in enumerate(sp):
            ax.axvspan(a, b, color=color, alpha=0.6, lw=0, zorder=0, label=label if i == 0 else None)


STATE_NAMES = {0: "idle", 1: "aligning", 2: "engaged", 3: "fault", 4: "safe"}


def mark_events(ax, run):
    """A vertical line at every state change: red (dashed) into fault/safe, grey (dotted) otherwise."""
    first_bad = first_other = True
    for t, node, _a, b in run.events[:60]:
        bad = b in (3, 4)
        label = None
        if bad and first_bad:
            label, first_bad = "fault / safe transition", False
        elif not bad and first_other:
            label, first_other = "state change", False
        ax.axvline(t, color="C3" if bad else "0.45", ls="--" if bad else ":", lw=1.0, zorder=1, label=label)


def fig_legend_layout(fig, axes_list, title):
    """One legend for the whole figure, under the title, so no curve is hidden behind it."""
    handles, labels = [], []
    for ax in axes_list:
        h, l = ax.get_legend_handles_labels()
        for hh, ll in zip(h, l):
            if ll and not ll.startswith("_") and ll not in labels:
                handles.append(hh)
                labels.append(ll)
    height = fig.get_size_inches()[1]
    ncol = min(len(labels), 4) or 1
    rows = int(math.ceil(len(labels) / float(ncol))) if labels else 0
    title_in = 0.22 * (title.count("\n") + 1)
    top_in = title_in + 0.2 * rows  # title + legend rows, inches (tight_layout adds its own pad)
    fig.suptitle(title, fontsize=12, y=1 - 0.08 / height, va="top")
    if labels:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1 - (0.12 + title_in) / height),
                   ncol=ncol, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 1 - top_in / height))


def amplitude(*arrays):
    import numpy as np
    vals = [np.nanmax(np.abs(a)) for a in arrays if len(a) and np.isfinite(a).any()]
    return max(vals) if vals else 0.0


def save(fig, path, written):
    fig.savefig(path, dpi=DPI)
    import matplotlib.pyplot as plt
    plt.close(fig)
    written.append(path)


# --------------------------------------------------------------------------------------------
# Run directory

def is_run_dir(d):
    return any(os.path.isfile(os.path.join(d, f)) for f in ("master.csv", "slave.csv", "metrics.json"))


def is_sweep_dir(d):
    return os.path.isfile(os.path.join(d, "summary.csv"))


class Run:
    """The logs of one run on a common time axis (CLOCK_MONOTONIC of the host, from the first cycle)."""

    def __init__(self, run_dir):
        import numpy as np
        self.dir = run_dir
        for name in ("master.csv", "slave.csv"):
            if not os.path.isfile(os.path.join(run_dir, name)):
                raise UsageError("%s: missing %s (a run directory holds config.yaml, master.csv, slave.csv, "
                                 "metrics.json)" % (run_dir, name))
        self.m = read_log(os.path.join(run_dir, "master.csv"))
        self.s = read_log(os.path.join(run_dir, "slave.csv"))
        mpath = os.path.join(run_dir, "metrics.json")
        self.metrics = read_json(mpath) if os.path.isfile(mpath) else None
        self.notes = []
        if self.metrics is None:
            self.notes.append("metrics.json is missing: the table shows only what the logs give.")
        for lg in (self.m, self.s):
            if len(lg) == 0:
                self.notes.append("%s has no complete data row." % os.path.basename(lg.path))
            if lg.dropped_last:
                self.notes.append("%s: the last line was incomplete (run cut short) and was ignored."
                                  % os.path.basename(lg.path))

        # Common time base: t_mono_s when both nodes logged it, else each node's own t_s.
        tm, ts = self.m.col("t_mono_s"), self.s.col("t_mono_s")
        if len(tm) and len(ts) and np.isfinite(tm).any() and np.isfinite(ts).any():
            t0 = min(np.nanmin(tm), np.nanmin(ts))
            self.tm, self.ts = tm - t0, ts - t0
        else:
            self.tm, self.ts = self.m.col("t_s"), self.s.col("t_s")
            if len(self.m) and len(self.s):
                self.notes.append("t_mono_s missing: master and slave are aligned on their own t_s only.")
        self.state_s = self.s.col("state")

        self.name = os.path.basename(os.path.abspath(run_dir))
        self.virtual = get(self.metrics, "virtual")
        self.clock = "virtual clock" if self.virtual else "host monotonic clock"
        self.netem = {d: get(self.metrics, "netem_words", d) for d in ("m2s", "s2m")}
        self.events = self._events()
        self.unit = get(self.metrics, "tracking", "unit", default="")
        self.force_unit = get(self.metrics, "force", "unit", default="N")
        self.scheme = get(self.metrics, "scheme", default="?")

        # Axes present: axis 0 always; a further axis only if it moves somewhere (2-DOF logs zeros).
        self.axes = []
        for a in range(3):
            cols = [self.m.col("x%d" % a), self.s.col("x%d" % a), self.m.col("ref%d" % a)]
            if a == 0 or any(np.nanmax(np.abs(c)) > 0 for c in cols if len(c) and np.isfinite(c).any()):
                self.axes.append(a)

        # Master -> slave position scale: metrics.json if it says so, else guess from amplitudes.
        k = num(get(self.metrics, "tracking", "slave_per_master"))
        if k is None:
            k = num(get(self.metrics, "slave_per_master"))
        self.scale_assumed = k is None
        if k is None:
            am = amplitude(*[self.m.col("x%d" % a) for a in self.axes])
            as_ = amplitude(*[self.s.col("x%d" % a) for a in self.axes])
            k = 1.0
            if am > 0 and as_ > 0 and not (0.2 <= as_ / am <= 5.0):
                k = 10.0 ** round(math.log10(as_ / am))
                self.notes.append("master->slave position scale not in metrics.json; assumed %g from the "
                                  "amplitudes (error.png uses it)." % k)
        self.k = k

        # Tracking error from the slave's first engaged cycle, master interpolated at slave instants.
        self.err_t = np.empty(0)
        self.err = {a: np.empty(0) for a in self.axes}
        eng = np.nonzero(self.state_s == ENGAGED)[0]
        self.engaged = len(eng) > 0
        if self.engaged and len(self.m) >= 2:
            order = np.argsort(self.tm, kind="stable")
            tmo = self.tm[order]
            keep = np.arange(len(self.ts)) >= eng[0]
            keep &= np.isfinite(self.ts) & (self.ts <= np.nanmax(tmo))
            self.err_t = self.ts[keep]
            for a in self.axes:
                xm = self.m.col("x%d" % a)[order]
                self.err[a] = self.s.col("x%d" % a)[keep] - self.k * np.interp(self.err_t, tmo, xm)
        if len(self.err_t):
            e2 = sum(self.err[a] ** 2 for a in self.axes)
            self.err_norm = np.sqrt(e2)
            fin = self.err_norm[np.isfinite(self.err_norm)]
            self.rms_logs = float(np.sqrt(np.mean(fin ** 2))) if len(fin) else None
        else:
            self.err_norm = np.empty(0)
            self.rms_logs = None

    def netem_words(self):
        """'m2s "delay 100ms" / s2m none' (what the emulator was told), or '' when unknown."""
        if self.metrics is None or get(self.metrics, "netem_words") is None:
            return ""
        w = lambda d: '"%s"' % self.netem[d] if self.netem.get(d) else "none"  # noqa: E731
        return "m2s %s / s2m %s" % (w("m2s"), w("s2m"))

    def caption(self):
        """Run name, scheme and netem words: what tells two figures apart."""
        nw = self.netem_words()
        return "run %s — scheme %s%s" % (self.name, self.scheme, (" — " + nw) if nw else "")

    def _events(self):
        """[(t, node, from_state, to_state)] of every state change in the two logs (common time axis)."""
        import numpy as np
        ev = []
        for lg, t, node in ((self.m, self.tm, "master"), (self.s, self.ts, "slave")):
            st = lg.col("state")
            if len(st) < 2:
                continue
            ch = np.nonzero(np.diff(np.nan_to_num(st, nan=-1)) != 0)[0] + 1
            for i in ch[:200]:
                ev.append((float(t[i]), node, int(st[i - 1]) if np.isfinite(st[i - 1]) else -1,
                           int(st[i]) if np.isfinite(st[i]) else -1))
        ev.sort()
        return ev

    def has_force(self):
        import numpy as np
        # metrics.json says whether the setup has a force at all (a SCARA run logs f columns, but
        # no force metric: no force plot); then the logs must show one.
        if self.metrics is not None and get(self.metrics, "force") is None:
            return False
        for lg in (self.m, self.s):
            for a in self.axes:
                c = lg.col("f%d" % a)
                if len(c) and np.isfinite(c).any() and np.nanmax(np.abs(c)) > 0:
                    return True
        return False


def pos_label(unit):
    return "position [%s]" % unit if unit else "position (logged units)"


def plot_tracking(run, out, written):
    import numpy as np
    import matplotlib.pyplot as plt
    n = len(run.axes)
    fig, axs = plt.subplots(n, 1, figsize=(10, 2.9 * n + 1.3), sharex=True, squeeze=False)
    twin = run.k != 1.0
    all_axes = []
    for row, a in enumerate(run.axes):
        ax = axs[row][0]
        shade_states(ax, run.ts, run.state_s)
        mark_events(ax, run)
        t, xm, ref = decimate(run.tm, run.m.col("x%d" % a), run.m.col("ref%d" % a))
        ax.plot(t, xm, color="C0", lw=1.3, label="master position")
        if np.isfinite(ref).any():
            ax.plot(t, ref, color="C2", lw=1.0, ls="--", label="operator reference")
        t2, xs = decimate(run.ts, run.s.col("x%d" % a))
        all_axes.append(ax)
        if twin:
            ax2 = ax.twinx()
            ax2.plot(t2, xs, color="C1", lw=1.3, label="slave position (right axis)")
            lo, hi = ax.get_ylim()
            lo2, hi2 = lo * run.k, hi * run.k
            ax2.set_ylim(min(lo2, hi2), max(lo2, hi2))
            ax.set_ylabel("master x%d [%s]" % (a, run.unit or "?"), color="C0")
            ax2.set_ylabel("slave x%d [%s]" % (a, run.unit or "?"), color="C1")
            all_axes.append(ax2)
        else:
            ax.plot(t2, xs, color="C1", lw=1.3, label="slave position")
            ax.set_ylabel("x%d [%s]" % (a, run.unit or "logged units"))
        if len(run.m) == 0 and len(run.s) == 0:
            ax.text(0.5, 0.5, "no samples logged", ha="center", va="center", transform=ax.transAxes, fontsize=12)
        ax.set_title("axis %d" % a, fontsize=10)
        ax.grid(True, alpha=0.3)
    axs[-1][0].set_xlabel("time [s] (%s, from the first cycle)" % run.clock)
    scale = ("\nright axis = %g x left axis%s" % (run.k, " (scale assumed)" if run.scale_assumed else "")) if twin else ""
    fig_legend_layout(fig, all_axes, "Position tracking — %s%s" % (run.caption(), scale))
    path = os.path.join(out, "tracking.png")
    save(fig, path, written)
    return path


def plot_error(run, out, written):
    import numpy as np
    import matplotlib.pyplot as plt
    n = len(run.axes) + (1 if len(run.axes) > 1 else 0)
    if not len(run.err_t):
        n = 1  # nothing to show per axis: one panel that says why
    fig, axs = plt.subplots(n, 1, figsize=(10, 2.5 * n + 1.3), sharex=True, squeeze=False)
    unit = " [%s]" % run.unit if run.unit else ""
    if not len(run.err_t):
        ax = axs[0][0]
        ax.text(0.5, 0.5, "no tracking error: the slave never engaged" if not run.engaged
                else "no overlap between master and slave logs", ha="center", va="center",
                transform=ax.transAxes, fontsize=12)
    ks = "" if run.k == 1.0 else "%g x " % run.k
    rows = [(a, run.err.get(a, np.empty(0)), "axis %d: e%d = slave x%d - %smaster x%d" % (a, a, a, ks, a))
            for a in run.axes]
    if len(run.axes) > 1:
        rows.append((None, run.err_norm, "error norm |e| over axes %s" % ", ".join(str(a) for a in run.axes)))
    rows = rows[:n]
    for i, (a, e, name) in enumerate(rows):
        ax = axs[i][0]
        shade_states(ax, run.ts, run.state_s)
        mark_events(ax, run)
        if len(run.err_t):
            t, ee = decimate(run.err_t, e)
            ax.plot(t, ee, color="C3" if a is None else "C4", lw=1.0)
            if a is None or len(run.axes) == 1:
                if run.rms_logs is not None:
                    ax.axhline(run.rms_logs, color="k", ls="--", lw=1,
                               label="RMS from logs = %.4g%s" % (run.rms_logs, unit))
                mr = num(get(run.metrics, "tracking", "rms"))
                if mr is not None:
                    # Keep the scale of the data: a disagreeing metrics value must not squash the curve.
                    lo, hi = ax.get_ylim()
                    off = not (lo <= mr <= hi + 0.5 * (hi - lo))
                    ax.axhline(mr, color="C2", ls=":", lw=1.8, label="RMS in metrics.json = %.4g%s%s"
                               % (mr, unit, " (off scale)" if off else ""))
                    if off:
                        ax.set_ylim(lo, hi)
            else:
                ax.axhline(0, color="k", lw=0.6)
        ax.set_ylabel(("|e|" if a is None else "e%d" % a) + unit)
        ax.set_title(name, fontsize=10)
        ax.grid(True, alpha=0.3)
    axs[-1][0].set_xlabel("time [s] (%s)" % run.clock)
    sc = "" if run.k == 1.0 else "\nmaster scaled by %g%s" % (run.k, " (assumed)" if run.scale_assumed else "")
    fig_legend_layout(fig, [r[0] for r in axs],
                      "Tracking error, slave - master at the same instant\n%s%s" % (run.caption(), sc))
    path = os.path.join(out, "error.png")
    save(fig, path, written)
    return path


def plot_force(run, out, written):
    import matplotlib.pyplot as plt
    n = len(run.axes)
    fig, axs = plt.subplots(n, 1, figsize=(10, 2.9 * n + 1.3), sharex=True, squeeze=False)
    fu = run.force_unit or "N"
    all_axes = []
    for row, a in enumerate(run.axes):
        ax = axs[row][0]
        shade_states(ax, run.ts, run.state_s)
        mark_events(ax, run)
        t2, fs = decimate(run.ts, run.s.col("f%d" % a))
        t, fm = decimate(run.tm, run.m.col("f%d" % a))
        am, as_ = amplitude(fm), amplitude(fs)
        ax.plot(t2, fs, color="C1", lw=1.2, label="slave sensed force")
        all_axes.append(ax)
        if am > 0 and as_ > 0 and not (0.2 <= am / as_ <= 5.0):
            ax2 = ax.twinx()
            ax2.plot(t, fm, color="C0", lw=1.2, label="master force (right axis)")
            ax2.set_ylabel("master f%d [%s]" % (a, fu), color="C0")
            ax.set_ylabel("slave f%d [%s]" % (a, fu), color="C1")
            all_axes.append(ax2)
        else:
            ax.plot(t, fm, color="C0", lw=1.2, label="master force")
            ax.set_ylabel("f%d [%s]" % (a, fu))
        ax.set_title("axis %d" % a, fontsize=10)
        ax.grid(True, alpha=0.3)
    axs[-1][0].set_xlabel("time [s] (%s)" % run.clock)
    fig_legend_layout(fig, all_axes, "Forces — %s" % run.caption())
    path = os.path.join(out, "force.png")
    save(fig, path, written)
    return path


def has_redundant_sensors(run):
    """The slave logged a secondary sensor (f_aux) and the force it sent (tx_f): an MMS slave."""
    import numpy as np
    c = run.s.col("f_aux0")
    return len(c) > 0 and len(run.s.col("tx_f0")) > 0 and np.isfinite(c).any() and np.nanmax(np.abs(c)) > 0


def plot_sensors(run, out, written):
    """Fig. 8 of Cahyadi & Yamamoto 2008: primary and secondary sensors and the fused output on the
    axis that saw contact (the largest fused force), fault events marked."""
    import matplotlib.pyplot as plt
    import numpy as np
    fu = run.force_unit or "N"
    best, axis = -1.0, 0
    for a in run.axes:
        c = run.s.col("tx_f%d" % a)
        v = float(np.nanmax(np.abs(c))) if len(c) and np.isfinite(c).any() else 0.0
        if v > best:
            best, axis = v, a
    fig, ax = plt.subplots(1, 1, figsize=(10, 4.2))
    shade_states(ax, run.ts, run.state_s)
    for col, color, label, lw in (("f%d", "C3", "primary (strain gauge), raw", 0.8),
                                  ("f_aux%d", "C2", "secondary (capacitive), raw", 0.8),
                                  ("tx_f%d", "k", "fused output (sent to the master)", 1.4)):
        t, y = decimate(run.ts, run.s.col(col % axis))
        ax.plot(t, y, color=color, lw=lw, label=label)
    faults = get(run.metrics, "faults", default=[]) or []
    for f in faults:
        ts = num(f.get("t_s")) if isinstance(f, dict) else None
        if ts is not None and "sensor" in str(f.get("cause", "")):
            ax.axvline(ts, color="C3", ls="--", lw=1.0)
    ax.set_ylabel("force axis %d [%s]" % (axis, fu))
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    fig_legend_layout(fig, [ax], "Redundant force sensing (fig. 8) — scheme %s, axis %d" % (run.scheme, axis))
    path = os.path.join(out, "sensors.png")
    save(fig, path, written)
    return path


def finite(a):
    import numpy as np
    return a[np.isfinite(a)]


def _hist(ax, data, color, title, xlabel, stats=None):
    """Histogram of the logged per-cycle values; the p50/p99/max lines are metrics.json's (`stats`,
    the node's figures over every accepted sample: one source of truth with report.md) when given,
    else computed here from the log (then labelled so)."""
    import numpy as np
    st = {k: num(stats.get(k)) for k in ("p50", "p99", "max")} if isinstance(stats, dict) else {}
    have = all(st.get(k) is not None for k in ("p50", "p99"))
    if len(data) == 0 and not have:
        ax.text(0.5, 0.5, "no samples", ha="center", va="center", transform=ax.transAxes, fontsize=11)
    else:
        if len(data):
            lo, hi = float(np.min(data)), float(np.max(data))
            if have and st.get("max") is not None:
                hi = max(hi, st["max"])
            bins = int(min(80, max(10, math.sqrt(len(data)))))
            if hi - lo < 1e-9:
                lo, hi = lo - 0.5, hi + 0.5
            ax.hist(data, bins=bins, range=(lo, hi), color=color, alpha=0.75, label="n = %d (log rows)" % len(data))
        if have:
            p50, p99, mx, src = st["p50"], st["p99"], st.get("max"), " (metrics.json)"
        else:
            p50, p99 = np.percentile(data, [50, 99])
            mx, src = float(np.max(data)), " (from the log)"
        ax.axvline(p50, color="k", ls="--", lw=1.2, label="p50 = %.3g ms%s" % (p50, src))
        ax.axvline(p99, color="C3", ls=":", lw=1.6, label="p99 = %.3g ms" % p99)
        if mx is not None:
            ax.axvline(mx, color="C4", ls="-.", lw=1.2, label="max = %.3g ms" % mx)
        ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("samples")
    ax.grid(True, alpha=0.3)


def plot_delay(run, out, written):
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(2, 2, figsize=(11, 7.5))
    m2s = finite(run.s.col("one_way_ms"))  # measured where it arrives: the slave
    s2m = finite(run.m.col("one_way_ms"))
    M = run.metrics or {}
    _hist(axs[0][0], m2s, "C0", "one-way delay master → slave (accepted)", "delay [ms]", get(M, "one_way_ms", "m2s"))
    _hist(axs[0][1], s2m, "C1", "one-way delay slave → master (accepted)", "delay [ms]", get(M, "one_way_ms", "s2m"))
    rtt = finite(run.m.col("rtt_ms"))
    _hist(axs[1][0], rtt, "C2", "round-trip time (measured at master)", "RTT [ms]", get(M, "rtt_ms"))
    ax = axs[1][1]
    for lg, t, color, name in ((run.s, run.ts, "C0", "master → slave"), (run.m, run.tm, "C1", "slave → master")):
        tt, d = decimate(t, lg.col("one_way_ms"))
        ax.plot(tt, d, ".", ms=1.5, color=color, label=name)
    mark_events(ax, run)
    ax.set_title("one-way delay over time", fontsize=10)
    ax.set_xlabel("time [s] (%s)" % run.clock)
    ax.set_ylabel("delay [ms]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, markerscale=8, loc="upper right")
    fig.suptitle("Network delay — %s" % run.caption(), fontsize=11)
    fig.tight_layout()
    path = os.path.join(out, "delay.png")
    save(fig, path, written)
    return path


def netem_losses(run_dir):
    """(lost, total) per direction from the emulator traces, if present and readable."""
    res = {}
    for d in ("m2s", "s2m"):
        p = os.path.join(run_dir, "netem_%s.csv" % d)
        if not os.path.isfile(p):
            continue
        try:
            with open(p, "r", encoding="utf-8", errors="replace") as f:
                rd = csv.reader(f)
                hdr = next(rd, None)
                if not hdr or "fate" not in hdr:
                    continue
                fi = hdr.index("fate")
                lost = total = 0
                for row in rd:
                    if len(row) != len(hdr):
                        continue
                    total += 1
                    lost += row[fi].strip() in ("0", "0.0")
            res[d] = (lost, total)
        except OSError:
            continue
    return res


def render_run(run_dir, out):
    """All figures and report.md of one run; returns the paths written."""
    os.makedirs(out, exist_ok=True)
    run = Run(run_dir)
    written = []
    figs = [("Position tracking", plot_tracking(run, out, written)),
            ("Tracking error", plot_error(run, out, written))]
    if run.has_force():
        figs.append(("Forces", plot_force(run, out, written)))
    if has_redundant_sensors(run):
        figs.append(("Force sensors and fused output", plot_sensors(run, out, written)))
    figs.append(("Network delay", plot_delay(run, out, written)))
    path = os.path.join(out, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write(run_markdown(run, figs, out))
    written.append(path)
    return written


def run_markdown(run, figs, out):
    M = run.metrics or {}
    unit = run.unit
    lines = ["# Run report: %s" % os.path.basename(os.path.abspath(run.dir)), ""]
    virt = get(M, "virtual")
    lines.append("Scheme **%s**, %s, duration %s, cycles master %s / slave %s, axes %s." % (
        run.scheme, "virtual time" if virt else ("live" if virt is not None else "mode unknown"),
        fmt(num(get(M, "duration_s")), "s"), fmt(get(M, "cycles", "master", default=len(run.m))),
        fmt(get(M, "cycles", "slave", default=len(run.s))), ", ".join(str(a) for a in run.axes)))
    lines.append("")
    if run.netem_words():
        lines += ["Network: %s." % md_escape(run.netem_words()), ""]
    ended = get(M, "ended")
    if isinstance(ended, dict):
        how = ended.get("how", "?")
        lines += ["Ended: **%s**%s." % (how, (" — " + md_escape(ended.get("detail"))) if ended.get("detail") else ""), ""]
    if get(M, "security") is not None:
        lines += ["DDS Security: %s." % ("on" if get(M, "security") else "off"), ""]
    lines.append("## Figures")
    lines.append("")
    for title, p in figs:
        rel = os.path.relpath(p, out)
        lines += ["### %s" % title, "", "![%s](%s)" % (title, rel), ""]
    lines += ["## Key metrics", "", "| metric | value |", "|---|---|"]
    tr_rms = num(get(M, "tracking", "rms"))
    row = lambda k, v: lines.append("| %s | %s |" % (k, v))  # noqa: E731
    row("tracking error RMS", fmt(tr_rms, unit) if tr_rms is not None else
        (fmt(run.rms_logs, unit) + " (from logs)" if run.rms_logs is not None else "—"))
    row("tracking error max", fmt(num(get(M, "tracking", "max")), unit))
    if get(M, "force") is not None:
        fu = get(M, "force", "unit", default="")
        row("force error RMS / max", "%s / %s" % (fmt(num(get(M, "force", "rms")), fu), fmt(num(get(M, "force", "max")), fu)))
    row("RTT p50 / p99 / max", "%s / %s / %s" % (fmt(num(get(M, "rtt_ms", "p50")), "ms"),
                                                 fmt(num(get(M, "rtt_ms", "p99")), "ms"),
                                                 fmt(num(get(M, "rtt_ms", "max")), "ms")))
    for d, name in (("m2s", "master → slave"), ("s2m", "slave → master")):
        row("one-way %s p50 / p99 (accepted samples)" % name, "%s / %s" % (fmt(num(get(M, "one_way_ms", d, "p50")), "ms"),
                                                        fmt(num(get(M, "one_way_ms", d, "p99")), "ms")))
        if get(M, "one_way_ms_all", d) is not None:
            row("one-way %s p50 / p99 (all arrivals)" % name, "%s / %s" % (
                fmt(num(get(M, "one_way_ms_all", d, "p50")), "ms"), fmt(num(get(M, "one_way_ms_all", d, "p99")), "ms")))
        a = get(M, "arrivals", d)
        if isinstance(a, dict) and num(a.get("rejected_share")) is not None:
            causes = ", ".join("%s %s" % (k, fmt(v)) for k, v in sorted((a.get("rejected_by_cause") or {}).items()))
            row("rejected %s" % name, "%s of %s arrivals%s" % (pct(a.get("rejected_share")), fmt(a.get("arrivals")),
                                                               (" (" + md_escape(causes) + ")") if causes else ""))
    row("loss master → slave / slave → master", "%s / %s" % (pct(get(M, "loss", "m2s")), pct(get(M, "loss", "s2m"))))
    row("overruns master / slave", "%s / %s" % (fmt(get(M, "overruns", "master")), fmt(get(M, "overruns", "slave"))))
    if get(M, "energy") is not None:
        row("channel energy", fmt(num(get(M, "energy", "channel_J")), "J"))
    faults = get(M, "faults", default=[]) or []
    row("faults", str(len(faults)) if isinstance(faults, list) else "—")
    st = get(M, "stable")
    row("stable", ("**yes**" if st else "**no**") if isinstance(st, bool) else "—")
    row("stability reason", md_escape(get(M, "stability_reason", default="—")))
    lines.append("")
    lines += ["## Faults", ""]
    if isinstance(faults, list) and faults:
        lines += ["| t [s] | node | cause |", "|---|---|---|"]
        for fl in faults:
            if isinstance(fl, dict):
                lines.append("| %s | %s | %s |" % (fmt(num(fl.get("t_s"))), md_escape(fl.get("node", "?")),
                                                   md_escape(fl.get("cause", "?"))))
    else:
        lines.append("none")
    lines.append("")
    nl = netem_losses(run.dir)
    if nl:
        lines += ["## Emulator traces", ""]
        for d, (lost, total) in sorted(nl.items()):
            lines.append("- %s: %d of %d samples dropped by the emulator" % (d, lost, total))
        lines.append("")
    notes = list(run.notes)
    if tr_rms is not None and run.rms_logs is not None and abs(run.rms_logs - tr_rms) > 0.1 * max(tr_rms, 1e-300):
        notes.append("the RMS recomputed from the logs (%.4g) differs from metrics.json (%.4g): the position "
                     "scale or alignment used here may not be the one metrics used." % (run.rms_logs, tr_rms))
    if notes:
        lines += ["## Notes", ""] + ["- " + n for n in notes] + [""]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Sweep directory

SUMMARY_FIXED = ["scheme", "tracking_rms", "tracking_max", "tracking_unit", "force_rms", "rtt_p50_ms", "rtt_p99_ms",
                 "one_way_m2s_p50_ms", "one_way_s2m_p50_ms", "loss_m2s", "loss_s2m", "overruns_master",
                 "overruns_slave", "faults", "energy_channel_J", "stable", "stability_reason", "dir", "cause"]


def parse_bool(s):
    s = (s or "").strip().lower()
    if s in ("1", "true", "yes"):
        return True
    if s in ("0", "false", "no"):
        return False
    return None


class Axis:
    def __init__(self, name, raw):
        self.name = name
        self.raw = raw  # per point, as written
        vals = [r.strip() for r in raw]
        nonempty = [v for v in vals if v != ""]
        self.numeric = bool(nonempty) and all(num(v) is not None for v in nonempty)
        if self.numeric:
            disp = {}
            for v in nonempty:
                disp.setdefault(float(v), v)
            self.values = sorted(disp)
            self.labels = [disp[v] for v in self.values]
            self.key = [float(v) if v != "" else None for v in vals]
        else:
            seen = []
            for v in nonempty:
                if v not in seen:
                    seen.append(v)
            self.values = seen
            self.labels = list(seen)
            self.key = [v if v != "" else None for v in vals]
        self.varies = len(self.values) > 1

    def index(self, i):
        k = self.key[i]
        return None if k is None else self.values.index(k)


class Sweep:
    def __init__(self, sweep_dir):
        self.dir = sweep_dir
        path = os.path.join(sweep_dir, "summary.csv")
        self.path = path
        try:
            f = open(path, "r", encoding="utf-8", errors="replace", newline="")
        except OSError as e:
            raise UsageError("cannot read %s: %s" % (path, e.strerror))
        with f:
            rd = csv.reader(f)
            try:
                header = next(rd, None)
                if not header:
                    raise MalformedError(path, 1, "empty file (expected a header: point,status,<axes>,scheme,...)")
                header = [h.strip() for h in header]
                for need in ("point", "status", "scheme", "tracking_rms"):
                    if need not in header:
                        raise MalformedError(path, 1, "header lacks column '%s' (expected point,status,<axes>,"
                                             "scheme,tracking_rms,...)" % need)
                i_st, i_sc = header.index("status"), header.index("scheme")
                if i_sc < i_st:
                    raise MalformedError(path, 1, "column 'scheme' comes before 'status' (axis columns lie between)")
                self.rows = []
                for row in rd:
                    if not row or all(c.strip() == "" for c in row):
                        continue
                    if len(row) != len(header):
                        raise MalformedError(path, rd.line_num, "expected %d fields, got %d" % (len(header), len(row)))
                    self.rows.append(dict(zip(header, row)))
            except csv.Error as e:
                raise MalformedError(path, rd.line_num, "CSV syntax: %s" % e)
        self.axis_names = header[i_st + 1:i_sc]
        self.axes = [Axis(n, [r[n] for r in self.rows]) for n in self.axis_names]
        self.rms = [num(r.get("tracking_rms")) if r.get("status", "").strip() == "done" else None for r in self.rows]
        self.stable = [parse_bool(r.get("stable")) for r in self.rows]
        units = [r.get("tracking_unit", "").strip() for r in self.rows if r.get("tracking_unit", "").strip()]
        self.unit = units[0] if units else ""
        schemes = []
        for r in self.rows:
            s = r.get("scheme", "").strip()
            if s and s not in schemes:
                schemes.append(s)
        self.schemes = schemes
        # Per-point verdict details from each point's metrics.json (rule, side, contact bounces).
        self.rule, self.bounces = [], []
        for r in self.rows:
            d = (r.get("dir") or r.get("point") or "").strip()
            mp = os.path.join(sweep_dir, d, "metrics.json") if d else ""
            m = None
            if mp and os.path.isfile(mp):
                try:
                    m = read_json(mp)
                except Exception:  # a damaged point file: the summary row still stands
                    m = None
            self.rule.append(get(m, "stability", "rule") if m else None)
            b = get(m, "contact", "bounces") if m else None
            self.bounces.append(int(b) if isinstance(b, (int, float)) else None)

    def label(self):
        return ", ".join(self.schemes) if self.schemes else "?"


def rank(vals):
    """Average ranks (ties share the mean rank)."""
    order = sorted(range(len(vals)), key=lambda i: vals[i])
    r = [0.0] * len(vals)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and vals[order[j + 1]] == vals[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2.0 + 1
        i = j + 1
    return r


def spearman(x, y):
    if len(x) < 2:
        return None
    rx, ry = rank(x), rank(y)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    sxx = sum((a - mx) ** 2 for a in rx)
    syy = sum((b - my) ** 2 for b in ry)
    if sxx == 0 or syy == 0:
        return None
    return sxy / math.sqrt(sxx * syy)


def trend(sw, axis):
    """Rank correlation of tracking RMS with `axis`, holding the other varying axes fixed (the
    correlation inside each slice, weighted by slice size), over stable and unstable points.
    Returns (rho, n_points, n_slices) or (None, n, 0)."""
    others = [a for a in sw.axes if a is not axis and a.varies]
    groups = {}
    for i in range(len(sw.rows)):
        if sw.rms[i] is None or axis.key[i] is None:
            continue
        g = tuple(o.key[i] for o in others)
        groups.setdefault(g, []).append((axis.values.index(axis.key[i]), sw.rms[i]))
    num_, den, n, ns = 0.0, 0, 0, 0
    for pts in groups.values():
        rho = spearman([p[0] for p in pts], [p[1] for p in pts])
        n += len(pts)
        if rho is None:
            continue
        num_ += rho * len(pts)
        den += len(pts)
        ns += 1
    if den == 0 or n < 3:
        return None, n, 0
    return num_ / den, n, ns


def trend_sentences(sw):
    out = []
    varying = [a for a in sw.axes if a.varies]
    for ax in varying:
        if not ax.numeric:
            means = {}
            for i in range(len(sw.rows)):
                if sw.rms[i] is not None and ax.key[i] is not None:
                    means.setdefault(ax.key[i], []).append(sw.rms[i])
            if len(means) >= 2:
                best = min(means, key=lambda v: sum(means[v]) / len(means[v]))
                out.append("%s is categorical (no order, so no trend): the lowest mean tracking RMS is at %s = %s."
                           % (ax.name, ax.name, best))
            continue
        rho, n, ns = trend(sw, ax)
        held = [o.name for o in varying if o is not ax]
        how = " within slices of fixed %s" % ", ".join(held) if held else ""
        if rho is None:
            out.append("Too few finished points to judge a trend of tracking error with %s (%d point(s))." % (ax.name, n))
        elif rho > 0.8:
            out.append("Tracking error grows with %s (rank correlation %.2f over %d points%s)." % (ax.name, rho, n, how))
        elif rho < -0.8:
            out.append("Tracking error decreases with %s (rank correlation %.2f over %d points%s)." % (ax.name, rho, n, how))
        else:
            out.append("No monotone trend of tracking error with %s (rank correlation %.2f over %d points%s)."
                       % (ax.name, rho, n, how))
    return out


def _stab_color(st):
    return {True: "C0", False: "C3"}.get(st, "0.5")


def plot_rms_vs(sw, axis, out, written):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    xs, ys, sts, missing = [], [], [], []
    for i in range(len(sw.rows)):
        k = axis.key[i]
        if k is None:
            continue
        x = k if axis.numeric else axis.values.index(k)
        if sw.rms[i] is None:
            missing.append((x, sw.rows[i].get("status", "?").strip() or "?"))
            continue
        xs.append(x)
        ys.append(sw.rms[i])
        sts.append(sw.stable[i])
    order = sorted(range(len(xs)), key=lambda j: xs[j])
    if xs and axis.numeric:  # a line between categories would suggest an order that is not there
        ax.plot([xs[j] for j in order], [ys[j] for j in order], color="0.6", lw=1, zorder=1)
    for st, marker, label, kw in ((True, "o", "stable", dict(color="C0", s=55)),
                                  (False, "x", "unstable", dict(color="C3", s=90, linewidths=2.2)),
                                  (None, "o", "stability unknown", dict(facecolors="none", edgecolors="0.4", s=55))):
        px = [xs[j] for j in range(len(xs)) if sts[j] is st]
        py = [ys[j] for j in range(len(xs)) if sts[j] is st]
        if px:
            ax.scatter(px, py, marker=marker, label=label, zorder=3, **kw)
    pos = [y for y in ys if y > 0]
    if pos and max(pos) / min(pos) > 100 and len(pos) == len(ys):
        ax.set_yscale("log")
    for x, st in missing:
        ax.annotate(st, xy=(x, 0.02), xycoords=("data", "axes fraction"), ha="center", fontsize=8, color="0.35",
                    rotation=90)
    if not axis.numeric:
        ax.set_xticks(range(len(axis.values)))
        ax.set_xticklabels(axis.labels, rotation=30 if len(axis.values) > 6 else 0)
        ax.set_xlim(-0.5, len(axis.values) - 0.5)
    elif len(axis.values) > 1:
        span = axis.values[-1] - axis.values[0]
        ax.set_xlim(axis.values[0] - 0.05 * span, axis.values[-1] + 0.05 * span)
    if not xs:
        ax.text(0.5, 0.5, "no finished points", ha="center", va="center", transform=ax.transAxes, fontsize=12)
    ax.set_xlabel(axis.name)
    ax.set_ylabel("tracking error RMS [%s]" % sw.unit if sw.unit else "tracking error RMS")
    ax.set_title("Tracking error RMS vs %s — scheme %s" % (axis.name, sw.label()), fontsize=11)
    ax.grid(True, alpha=0.3, which="both")
    if xs:
        ax.legend(fontsize=9)
    fig.tight_layout()
    path = os.path.join(out, "rms_vs_%s.png" % safe_name(axis.name))
    save(fig, path, written)
    return path


def plot_rms_per_category(sw, cat, numax, out, written):
    """One line of tracking RMS against the numeric axis per value of the categorical axis (e.g.
    RMS vs delay per scheme); unstable points crossed."""
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    for ci, cv in enumerate(cat.values):
        pts = []
        for i in range(len(sw.rows)):
            if cat.index(i) != ci or sw.rms[i] is None:
                continue
            x = numax.key[i]
            if x is None:
                continue
            pts.append((x, sw.rms[i], sw.stable[i]))
        pts.sort()
        if not pts:
            continue
        color = "C%d" % (ci % 10)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=color, lw=1.4, marker="o", ms=4,
                label=cat.labels[ci])
        bad = [p for p in pts if p[2] is False]
        if bad:
            ax.scatter([p[0] for p in bad], [p[1] for p in bad], marker="x", s=90, color="C3", linewidths=2.2,
                       zorder=3)
    ys = [x for x in sw.rms if x is not None and x > 0]
    if ys and max(ys) / min(ys) > 100:
        ax.set_yscale("log")
    ax.set_xlabel(numax.name)
    ax.set_ylabel("tracking error RMS [%s]" % sw.unit if sw.unit else "tracking error RMS")
    ax.set_title("Tracking error RMS vs %s per %s (x = unstable)" % (numax.name, cat.name), fontsize=11)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(out, "rms_vs_%s_per_%s.png" % (safe_name(numax.name), safe_name(cat.name)))
    save(fig, path, written)
    return path


def plot_stability_map(sw, ax_x, ax_y, out, written):
    import numpy as np
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.patches import Patch, Rectangle
    nx, ny = len(ax_x.values), len(ax_y.values)
    M = np.full((ny, nx), np.nan)
    U = np.zeros((ny, nx), dtype=bool)
    S = [[None] * nx for _ in range(ny)]  # status text of cells without a value
    count = np.zeros((ny, nx), dtype=int)
    R = [[None] * nx for _ in range(ny)]  # rule of an unstable cell (metrics.json stability.rule)
    B = [[None] * nx for _ in range(ny)]  # contact bounces (contact tasks)
    for i in range(len(sw.rows)):
        cx, cy = ax_x.index(i), ax_y.index(i)
        if cx is None or cy is None:
            continue
        count[cy, cx] += 1
        if sw.stable[i] is False and sw.rule[i]:
            R[cy][cx] = sw.rule[i].replace("_", " ")
        if sw.bounces[i] is not None:
            B[cy][cx] = sw.bounces[i] if B[cy][cx] is None else max(B[cy][cx], sw.bounces[i])
        if sw.rms[i] is None:
            S[cy][cx] = sw.rows[i].get("status", "").strip() or "n/a"
            continue
        # More than two varying axes: a cell shows the worst point over the others.
        M[cy, cx] = sw.rms[i] if np.isnan(M[cy, cx]) else max(M[cy, cx], sw.rms[i])
        U[cy, cx] |= sw.stable[i] is False
    fin = M[np.isfinite(M)]
    pos = fin[fin > 0]
    if len(pos) and len(pos) == len(fin) and pos.max() / pos.min() > 100:
        norm = LogNorm(vmin=pos.min(), vmax=pos.max())
        scale = "log color scale"
    else:
        norm = Normalize(vmin=fin.min() if len(fin) else 0, vmax=fin.max() if len(fin) else 1)
        scale = "linear color scale"
    fig, ax = plt.subplots(figsize=(max(6.5, 1.25 * nx + 3.2), max(4.5, 0.85 * ny + 2.4)))
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("0.88")
    im = ax.imshow(np.ma.masked_invalid(M), origin="lower", cmap=cmap, norm=norm, aspect="auto",
                   extent=(-0.5, nx - 0.5, -0.5, ny - 0.5))
    cb = fig.colorbar(im, ax=ax)
    cb.set_label("tracking error RMS [%s]" % sw.unit if sw.unit else "tracking error RMS")
    fs = 9 if nx * ny <= 40 else 7
    for cy in range(ny):
        for cx in range(nx):
            v = M[cy, cx]
            if np.isfinite(v):
                r, g, b, _ = cmap(norm(v))
                color = "white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.5 else "black"
                txt = "%.3g" % v + ("\n" + (R[cy][cx] or "unstable") if U[cy, cx] else "")
                if B[cy][cx] is not None:
                    txt += "\n%d bounce%s" % (B[cy][cx], "" if B[cy][cx] == 1 else "s")
                if U[cy, cx]:
                    ax.add_patch(Rectangle((cx - 0.5, cy - 0.5), 1, 1, fill=False, hatch="xx", edgecolor="red",
                                           lw=0, alpha=0.9))
                    ax.add_patch(Rectangle((cx - 0.47, cy - 0.47), 0.94, 0.94, fill=False, edgecolor="red", lw=2))
                ax.text(cx, cy, txt, ha="center", va="center", fontsize=fs, color=color, fontweight="bold",
                        bbox=dict(boxstyle="round,pad=0.15", fc=(r, g, b, 0.75), lw=0) if U[cy, cx] else None)
            else:
                ax.text(cx, cy, S[cy][cx] or ("no point" if count[cy, cx] == 0 else "n/a"), ha="center",
                        va="center", fontsize=fs, color="0.3", style="italic")
    ax.set_xticks(range(nx))
    ax.set_xticklabels(ax_x.labels, rotation=30 if nx > 6 else 0)
    ax.set_yticks(range(ny))
    ax.set_yticklabels(ax_y.labels)
    ax.set_xlabel(ax_x.name)
    ax.set_ylabel(ax_y.name)
    extra = [a.name for a in sw.axes if a.varies and a is not ax_x and a is not ax_y]
    sub = (" (worst over %s)" % ", ".join(extra)) if extra else ""
    ax.set_title("Tracking error RMS over %s × %s%s\nscheme %s, %s" % (ax_x.name, ax_y.name, sub, sw.label(), scale),
                 fontsize=11)
    if U.any():
        ax.legend(handles=[Patch(facecolor="none", edgecolor="red", hatch="xx", label="unstable")],
                  loc="upper left", bbox_to_anchor=(0, -0.12 if nx <= 6 else -0.2), fontsize=9, frameon=False)
    fig.tight_layout()
    path = os.path.join(out, "stability_map.png")
    save(fig, path, written)
    return path


def render_sweep(sweep_dir, out, with_runs):
    os.makedirs(out, exist_ok=True)
    sw = Sweep(sweep_dir)
    written = []
    figs = []
    notes = []
    varying = [a for a in sw.axes if a.varies]
    if len(varying) >= 2:
        figs.append(("Stability map", plot_stability_map(sw, varying[0], varying[1], out, written)))
        if len(varying) == 2 and varying[0].numeric != varying[1].numeric:
            cat, numax = (varying[1], varying[0]) if varying[0].numeric else (varying[0], varying[1])
            figs.append(("Tracking RMS vs %s per %s" % (numax.name, cat.name),
                         plot_rms_per_category(sw, cat, numax, out, written)))
        if len(varying) > 2:
            notes.append("%d axes vary; the map shows %s × %s and each cell the worst point over %s."
                         % (len(varying), varying[0].name, varying[1].name, ", ".join(a.name for a in varying[2:])))
    elif sw.axes and sw.rows:
        ax = varying[0] if varying else sw.axes[0]
        figs.append(("Tracking RMS vs %s" % ax.name, plot_rms_vs(sw, ax, out, written)))
        if len(sw.axes) > 1:
            notes.append("only %s varies, so the RMS is plotted against it alone." % ax.name)
    elif sw.rows:
        point_axis = Axis("point", [r["point"] for r in sw.rows])
        figs.append(("Tracking RMS per point", plot_rms_vs(sw, point_axis, out, written)))

    point_reports = {}
    errors = []
    if with_runs:
        for r in sw.rows:
            d = (r.get("dir") or r.get("point") or "").strip()
            pdir = os.path.join(sweep_dir, d)
            if not d or not os.path.isdir(pdir) or not is_run_dir(pdir):
                continue
            try:
                w = render_run(pdir, os.path.join(out, d))
                written += w
                point_reports[r["point"]] = os.path.relpath(w[-1], out)
            except (MalformedError, UsageError) as e:
                errors.append(e)
                notes.append("point %s: not rendered: %s" % (r["point"], e))
                print("teleop_report: point %s: %s" % (r["point"], e), file=sys.stderr)

    L = ["# Sweep report: %s" % os.path.basename(os.path.abspath(sweep_dir)), ""]
    done = sum(1 for x in sw.rms if x is not None)
    n_unst = sum(1 for i in range(len(sw.rows)) if sw.stable[i] is False and sw.rms[i] is not None)
    L.append("Scheme **%s**; %d point(s), %d finished, %d unstable; axes: %s." % (
        sw.label(), len(sw.rows), done, n_unst,
        ", ".join("%s (%d values)" % (a.name, len(a.values)) for a in sw.axes) or "none"))
    L.append("")
    L += ["## Trend", ""]
    ts = trend_sentences(sw)
    L += ["- " + t for t in ts] if ts else ["- No axis varies: no trend to state."]
    L.append("")
    if figs:
        L += ["## Figures", ""]
        for title, p in figs:
            L += ["### %s" % title, "", "![%s](%s)" % (title, os.path.relpath(p, out)), ""]
    unit = " [%s]" % sw.unit if sw.unit else ""
    L += ["## Points", ""]
    hdr = ["point"] + [a.name for a in sw.axes] + ["tracking RMS" + unit, "stable", "status"]
    if any(r.get("cause", "").strip() for r in sw.rows):
        hdr.append("cause")
    if point_reports:
        hdr.append("run report")
    L.append("| " + " | ".join(md_escape(h) for h in hdr) + " |")
    L.append("|" + "---|" * len(hdr))
    for i, r in enumerate(sw.rows):
        cells = [r["point"]] + [r[a] for a in sw.axis_names]
        cells.append(fmt(sw.rms[i]))
        cells.append({True: "yes", False: "**no**"}.get(sw.stable[i], "—"))
        cells.append(r.get("status", ""))
        if "cause" in hdr:
            cells.append(r.get("cause", ""))
        if point_reports:
            rp = point_reports.get(r["point"])
            cells.append("[report](%s)" % rp if rp else "")
        L.append("| " + " | ".join(md_escape(c) for c in cells) + " |")
    L.append("")
    if notes:
        L += ["## Notes", ""] + ["- " + n for n in notes] + [""]
    path = os.path.join(out, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(L))
    written.append(path)
    return written, errors


# --------------------------------------------------------------------------------------------
# Several runs compared: overlays and a side-by-side table

# (column, path in metrics.json); a missing value is "—" (markdown) or empty (CSV).
COMPARE_ROWS = [
    ("scheme", ("scheme",)), ("virtual", ("virtual",)), ("netem m2s", ("netem_words", "m2s")),
    ("netem s2m", ("netem_words", "s2m")), ("duration_s", ("duration_s",)), ("run_s", ("run_s",)),
    ("completed", ("completed",)), ("tracking_rms", ("tracking", "rms")), ("tracking_max", ("tracking", "max")),
    ("tracking_unit", ("tracking", "unit")), ("force_rms", ("force", "rms")), ("rtt_p50_ms", ("rtt_ms", "p50")),
    ("rtt_p99_ms", ("rtt_ms", "p99")), ("rtt_max_ms", ("rtt_ms", "max")),
    ("one_way_m2s_p50_ms", ("one_way_ms", "m2s", "p50")), ("one_way_m2s_p99_ms", ("one_way_ms", "m2s", "p99")),
    ("one_way_s2m_p50_ms", ("one_way_ms", "s2m", "p50")), ("one_way_s2m_p99_ms", ("one_way_ms", "s2m", "p99")),
    ("one_way_all_m2s_p50_ms", ("one_way_ms_all", "m2s", "p50")),
    ("one_way_all_s2m_p50_ms", ("one_way_ms_all", "s2m", "p50")),
    ("rejected_m2s", ("arrivals", "m2s", "rejected_share")), ("rejected_s2m", ("arrivals", "s2m", "rejected_share")),
    ("loss_m2s", ("loss", "m2s")), ("loss_s2m", ("loss", "s2m")), ("energy_channel_J", ("energy", "channel_J")),
    ("stable", ("stable",)), ("stability_reason", ("stability_reason",)),
]


def compare_value(M, path):
    if path == ("faults",):
        return len(get(M, "faults", default=[]) or [])
    return get(M, *path)


def unique_names(runs):
    names, seen = [], {}
    for r in runs:
        n = r.name
        if n in seen:
            seen[n] += 1
            n = "%s (%d)" % (n, seen[n])
        else:
            seen[n] = 1
        names.append(n)
    return names


def render_compare(dirs, out):
    """compare.png (tracking error and one-way delays over time, one colour per run; legend = run
    name + netem words), compare.md and compare.csv (one column per run)."""
    import numpy as np
    import matplotlib.pyplot as plt
    os.makedirs(out, exist_ok=True)
    runs = [Run(d) for d in dirs]
    names = unique_names(runs)
    written = []
    fig, axs = plt.subplots(3, 1, figsize=(11, 10), sharex=True)
    for i, (r, n) in enumerate(zip(runs, names)):
        color = "C%d" % (i % 10)
        label = n + ((" — " + r.netem_words()) if r.netem_words() else "")
        if len(r.err_t):
            t, e = decimate(r.err_t, r.err_norm)
            axs[0].plot(t, e, color=color, lw=1.0, label=label)
        else:
            axs[0].plot([], [], color=color, label=label + " (no tracking error: never engaged)")
        for ax, lg, tt in ((axs[1], r.s, r.ts), (axs[2], r.m, r.tm)):
            t, d = decimate(tt, lg.col("one_way_ms"))
            ax.plot(t, d, ".", ms=1.5, color=color)
        for t, _node, _a, b in r.events:
            if b in (3, 4):
                for ax in axs:
                    ax.axvline(t, color=color, ls="--", lw=0.8)
    unit = runs[0].unit if len({r.unit for r in runs}) == 1 else ""
    axs[0].set_ylabel("|e|" + (" [%s]" % unit if unit else ""))
    axs[0].set_title("tracking error norm, slave - master at the same instant (dashed: fault/safe)", fontsize=10)
    axs[1].set_ylabel("delay [ms]")
    axs[1].set_title("one-way delay master → slave (accepted samples)", fontsize=10)
    axs[2].set_ylabel("delay [ms]")
    axs[2].set_title("one-way delay slave → master (accepted samples)", fontsize=10)
    clocks = {r.clock for r in runs}
    axs[2].set_xlabel("time [s] (%s, from each run's first cycle)" % " / ".join(sorted(clocks)))
    for ax in axs:
        ax.grid(True, alpha=0.3)
    fig_legend_layout(fig, [axs[0]], "Comparison of %d runs — schemes %s" % (
        len(runs), ", ".join(sorted({r.scheme for r in runs}))))
    path = os.path.join(out, "compare.png")
    save(fig, path, written)

    header = ["metric"] + names
    rows = []
    for key, pth in COMPARE_ROWS + [("faults", ("faults",))]:
        rows.append([key] + [compare_value(r.metrics or {}, pth) for r in runs])
    cpath = os.path.join(out, "compare.csv")
    with open(cpath, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in rows:
            w.writerow([row[0]] + ["" if v is None else v for v in row[1:]])
    written.append(cpath)
    L = ["# Comparison of %d runs" % len(runs), "", "![compare](compare.png)", "",
         "| " + " | ".join(md_escape(h) for h in header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        L.append("| " + " | ".join([row[0]] + [md_escape(fmt(v)) for v in row[1:]]) + " |")
    L += ["", "Runs:", ""] + ["- %s: `%s`" % (n, os.path.abspath(r.dir)) for n, r in zip(names, runs)] + [""]
    mpath = os.path.join(out, "compare.md")
    with open(mpath, "w", encoding="utf-8") as f:
        f.write("\n".join(L))
    written.append(mpath)
    return written


# --------------------------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(prog="teleop_report.py",
                                 description="PNG figures and report.md for a teleop run or sweep directory; "
                                             "several run directories: compare.png, compare.md, compare.csv.")
    ap.add_argument("dir", nargs="+", help="a run directory (master.csv, slave.csv, metrics.json), a sweep "
                                           "directory (summary.csv), or several run directories to compare")
    ap.add_argument("--runs", action="store_true", help="sweep: also render every point's run figures")
    ap.add_argument("--out", metavar="OUTDIR", help="where to write (default: DIR; required to compare runs)")
    args = ap.parse_args(argv)
    try:
        for d in args.dir:
            if not os.path.exists(d):
                raise UsageError("%s: no such directory (expected a run or sweep directory)" % d)
            if not os.path.isdir(d):
                raise UsageError("%s: not a directory (expected a run or sweep directory)" % d)
        if len(args.dir) > 1:
            for d in args.dir:
                if not is_run_dir(d):
                    raise UsageError("%s: not a run directory (master.csv, slave.csv, metrics.json); only runs "
                                     "can be compared" % d)
            if not args.out:
                raise UsageError("comparing %d runs needs --out DIR (where compare.png, compare.md, compare.csv go)"
                                 % len(args.dir))
            ensure_matplotlib()
            for p in render_compare(args.dir, args.out):
                print(p)
            return 0
        d = args.dir[0]
        sweep, run = is_sweep_dir(d), is_run_dir(d)
        if not sweep and not run:
            raise UsageError("%s: neither a run directory (master.csv, slave.csv, metrics.json) nor a sweep "
                             "directory (summary.csv)" % d)
        ensure_matplotlib()
        out = args.out or d
        try:
            os.makedirs(out, exist_ok=True)
        except OSError as e:
            raise UsageError("--out %s: cannot create directory: %s" % (out, e.strerror))
        errors = []
        if sweep:
            written, errors = render_sweep(d, out, args.runs)
        else:
            written = render_run(d, out)
        for p in written:
            print(p)
        return 1 if errors else 0
    except UsageError as e:
        print("teleop_report: %s" % e, file=sys.stderr)
        return 2
    except MalformedError as e:
        print("teleop_report: malformed input: %s" % e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
