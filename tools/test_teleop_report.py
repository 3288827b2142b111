#!/usr/bin/env python3
"""Self-test of tools/teleop_report.py: fabricates a run directory and sweep directories in a temp
dir, runs the script as `teleop report` does (a subprocess) and checks what a user relies on: the
figures exist and are real PNGs, report.md carries the metrics, the trend sentence appears only when
true, and the exit codes (0 ok, 1 malformed file, 2 missing/unknown directory).

    python3 tools/test_teleop_report.py        (exit status 0 = all passed)

TELEOP_REPORT_SCRIPT overrides the script under test (default: teleop_report.py next to this file).
Standard library only; deterministic (fixed seed).
"""

import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.environ.get("TELEOP_REPORT_SCRIPT", os.path.join(HERE, "teleop_report.py"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

COLUMNS = ["t_s", "t_mono_s", "state", "x0", "x1", "x2", "v0", "v1", "v2", "f0", "f1", "f2", "u0", "u1", "u2",
           "rx0", "rx1", "rx2", "rf0", "rf1", "rf2", "r_valid", "r_age_ms", "r_seq", "rtt_ms", "one_way_ms",
           "ref0", "ref1", "ref2", "energy_J", "flags"]


def run_script(*args):
    p = subprocess.run([sys.executable, SCRIPT] + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       universal_newlines=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def cell(v):
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return repr(v) if isinstance(v, float) else str(v)


def write_run(d, *, seconds=2.0, rate=500, delay_s=0.05, amp=0.1, force=True, truncate_last=False, seed=1):
    """A 2-DOF run (axis 2 all zero): master a sine, slave the same delayed by delay_s; the slave
    aligns for 0.2 s, engages, and faults at 1.8 s."""
    os.makedirs(d, exist_ok=True)
    rng = random.Random(seed)
    n = int(seconds * rate)
    t0 = 1234.5  # CLOCK_MONOTONIC-like offset; the slave starts 3 ms after the master
    w = 2 * math.pi * 0.8

    def pos(t):
        return (amp * math.sin(w * t), 0.5 * amp * math.cos(w * t), 0.0)

    with open(os.path.join(d, "master.csv"), "w") as fm, open(os.path.join(d, "slave.csv"), "w") as fs:
        fm.write(",".join(COLUMNS) + "\n")
        fs.write(",".join(COLUMNS) + "\n")
        for i in range(n):
            t = i / rate
            xm = pos(t)
            ow_s2m = 30.0 + rng.gauss(0, 2.0)
            rowm = {"t_s": t, "t_mono_s": t0 + t, "state": 2, "rtt_ms": 80.0 + rng.gauss(0, 3.0),
                    "one_way_ms": ow_s2m if i % 2 == 0 else float("nan"), "energy_J": 0.0, "flags": 0,
                    "r_valid": 1, "r_age_ms": 1.0, "r_seq": i}
            ts = t + 0.003
            xs = pos(max(0.0, ts - delay_s))
            state = 1 if ts < 0.2 else (3 if ts > 1.8 else 2)
            rows = {"t_s": t, "t_mono_s": t0 + ts, "state": state, "rtt_ms": float("nan"),
                    "one_way_ms": delay_s * 1e3 + rng.gauss(0, 1.5), "energy_J": 0.0, "flags": 0,
                    "r_valid": 1, "r_age_ms": 1.0, "r_seq": i}
            for a in range(3):
                rowm["x%d" % a], rows["x%d" % a] = xm[a], xs[a]
                rowm["v%d" % a] = rows["v%d" % a] = 0.0
                fs_a = (2.0 * math.sin(w * t) if a < 2 else 0.0) if force else 0.0
                rows["f%d" % a], rowm["f%d" % a] = fs_a, 0.9 * fs_a
                rowm["u%d" % a] = rows["u%d" % a] = 0.0
                rowm["rx%d" % a], rows["rx%d" % a] = xs[a], xm[a]
                rowm["rf%d" % a] = rows["rf%d" % a] = 0.0
                rowm["ref%d" % a], rows["ref%d" % a] = xm[a] * 1.02, float("nan")
            fm.write(",".join(cell(rowm[c]) for c in COLUMNS) + "\n")
            fs.write(",".join(cell(rows[c]) for c in COLUMNS) + "\n")
        if truncate_last:
            fm.write("2.0,1236.5,2,0.01")  # a crash cut the last line
    metrics = {
        "scheme": "position_error", "virtual": True, "duration_s": seconds,
        "cycles": {"master": n, "slave": n},
        "tracking": {"rms": 0.0123, "max": 0.0456, "unit": "m", "samples": n},
        "force": {"rms": 0.21, "max": 0.5, "unit": "N"},
        "rtt_ms": {"p50": 80.1, "p99": 87.2, "max": 90.0, "n": n},
        "one_way_ms": {"m2s": {"p50": 50.2, "p99": 53.9, "max": 55.0, "n": n},
                       "s2m": {"p50": 30.3, "p99": 34.8, "max": 36.0, "n": n // 2}},
        "loss": {"m2s": 0.015, "s2m": 0.0},
        "overruns": {"master": 3, "slave": 0},
        "faults": [{"t_s": 1.8, "node": "slave", "cause": "stale master sample"}],
        "energy": {"channel_J": 0.002},
        "stable": True, "stability_reason": "bounded",
    }
    with open(os.path.join(d, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2)
    with open(os.path.join(d, "config.yaml"), "w") as f:
        f.write("name: synthetic\nduration_s: %g\n" % seconds)
    return metrics


SUMMARY_TAIL = ["scheme", "tracking_rms", "tracking_max", "tracking_unit", "force_rms", "rtt_p50_ms", "rtt_p99_ms",
                "one_way_m2s_p50_ms", "one_way_s2m_p50_ms", "loss_m2s", "loss_s2m", "overruns_master",
                "overruns_slave", "faults", "energy_channel_J", "stable", "stability_reason", "dir", "cause"]


def write_summary(d, axes, points):
    """points: list of (axis values tuple, rms or None, stable or None, status)."""
    os.makedirs(d, exist_ok=True)
    lines = [",".join(["point", "status"] + axes + SUMMARY_TAIL)]
    for i, (vals, rms, stable, status) in enumerate(points):
        pid = "p%03d" % i
        tail = ["position_error", "" if rms is None else repr(rms), "" if rms is None else repr(3 * rms), "m", "",
                "80", "88", "50", "30", "0", "0", "0", "0", "0", "",
                "" if stable is None else ("1" if stable else "0"),
                "" if stable is None else ("bounded" if stable else "tracking error growing"), pid,
                "crashed" if status == "failed" else ""]
        lines.append(",".join([pid, status] + [str(v) for v in vals] + tail))
    with open(os.path.join(d, "summary.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="teleop_report_test_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def assertPng(self, path):
        self.assertTrue(os.path.isfile(path), "missing figure " + path)
        with open(path, "rb") as f:
            head = f.read(8)
        self.assertEqual(head, PNG_MAGIC, path + " is not a PNG")
        self.assertGreater(os.path.getsize(path), 10000, path + " is suspiciously small")

    def read(self, path):
        with open(path, encoding="utf-8") as f:
            return f.read()

    def test_run_dir_figures_and_report(self):
        d = os.path.join(self.tmp, "run")
        write_run(d, truncate_last=True)
        rc, out, err = run_script(d)
        self.assertEqual(rc, 0, err)
        for name in ("tracking.png", "error.png", "force.png", "delay.png"):
            self.assertPng(os.path.join(d, name))
            self.assertIn(os.path.join(d, name), out, "written path not printed")
        md = self.read(os.path.join(d, "report.md"))
        for name in ("tracking.png", "error.png", "force.png", "delay.png"):
            self.assertIn("](%s)" % name, md)
        for text in ("position_error", "0.0123 m", "0.0456 m", "80.1 ms", "87.2 ms", "50.2 ms", "30.3 ms",
                     "1.5 %", "3 / 0", "stale master sample", "bounded", "**yes**"):
            self.assertIn(text, md, "report.md lacks %r" % text)
        self.assertIn("incomplete", md, "the ignored truncated last line is not noted")

    def test_run_without_force_and_out_dir(self):
        d = os.path.join(self.tmp, "run")
        o = os.path.join(self.tmp, "elsewhere", "figs")
        write_run(d, force=False)
        rc, out, err = run_script(d, "--out", o)
        self.assertEqual(rc, 0, err)
        self.assertPng(os.path.join(o, "tracking.png"))
        self.assertFalse(os.path.exists(os.path.join(o, "force.png")), "force.png drawn although all forces are 0")
        self.assertFalse(os.path.exists(os.path.join(d, "report.md")), "wrote into DIR despite --out")
        self.assertIn("0.0123", self.read(os.path.join(o, "report.md")))

    def test_no_force_plot_when_setup_has_no_force(self):
        d = os.path.join(self.tmp, "scara")
        m = write_run(d, force=True)
        del m["force"]  # a SCARA run: f columns logged, but the setup has no force metric
        with open(os.path.join(d, "metrics.json"), "w") as f:
            json.dump(m, f)
        rc, out, err = run_script(d)
        self.assertEqual(rc, 0, err)
        self.assertFalse(os.path.exists(os.path.join(d, "force.png")))

    def test_titles_name_run_and_netem_and_clock(self):
        d = os.path.join(self.tmp, "d250")
        m = write_run(d)
        m["netem_words"] = {"m2s": "delay 250ms", "s2m": "delay 250ms"}
        m["virtual"] = True
        with open(os.path.join(d, "metrics.json"), "w") as f:
            json.dump(m, f)
        # In the interpreter that has numpy (the script re-executes itself the same way).
        py = sys.executable
        if subprocess.run([py, "-c", "import numpy"], stderr=subprocess.DEVNULL).returncode != 0:
            py = "/usr/bin/python3"
        probe = ("import sys; sys.path.insert(0, %r); import teleop_report as t; r = t.Run(%r); "
                 "print(r.caption()); print(r.clock); print(any(b == 3 for _t, _n, _a, b in r.events))"
                 % (os.path.dirname(SCRIPT), d))
        p = subprocess.run([py, "-c", probe], stdout=subprocess.PIPE, universal_newlines=True, check=True)
        caption, clock, fault_event = p.stdout.splitlines()
        self.assertEqual(caption, 'run d250 — scheme position_error — m2s "delay 250ms" / s2m "delay 250ms"')
        self.assertEqual(clock, "virtual clock")
        self.assertEqual(fault_event, "True", "the slave's fault is an event")
        rc, out, err = run_script(d)
        self.assertEqual(rc, 0, err)
        self.assertIn('m2s "delay 250ms"', self.read(os.path.join(d, "report.md")))

    def test_compare_runs(self):
        a, b = os.path.join(self.tmp, "d0"), os.path.join(self.tmp, "d250")
        write_run(a, delay_s=0.0)
        m = write_run(b, delay_s=0.25)
        m["netem_words"] = {"m2s": "delay 250ms", "s2m": ""}
        with open(os.path.join(b, "metrics.json"), "w") as f:
            json.dump(m, f)
        o = os.path.join(self.tmp, "cmp")
        rc, out, err = run_script(a, b)
        self.assertEqual(rc, 2, "comparing needs --out")
        rc, out, err = run_script(a, b, "--out", o)
        self.assertEqual(rc, 0, err)
        self.assertPng(os.path.join(o, "compare.png"))
        md = self.read(os.path.join(o, "compare.md"))
        self.assertIn("| metric | d0 | d250 |", md)
        self.assertIn("delay 250ms", md)
        with open(os.path.join(o, "compare.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], ["metric", "d0", "d250"])
        self.assertIn(["tracking_rms", "0.0123", "0.0123"], rows)

    def test_sweep_grid_map_trend_and_runs(self):
        d = os.path.join(self.tmp, "sweep")
        pts = []
        # 3 delays x 2 QoS, rows deliberately not sorted; RMS grows with delay in both QoS slices.
        for delay in (100, 0, 50):
            for j, qos in enumerate(("udp", "reliable")):
                rms = 0.001 * (1 + delay / 10.0) * (1 + j)
                pts.append(((delay, qos), rms, delay < 100, "done"))
        pts[-1] = ((50, "reliable"), None, None, "failed")
        write_summary(d, ["network.m2s.delay_ms", "dds.qos"], pts)
        write_run(os.path.join(d, "p000"))
        rc, out, err = run_script(d, "--runs")
        self.assertEqual(rc, 0, err)
        self.assertPng(os.path.join(d, "stability_map.png"))
        self.assertPng(os.path.join(d, "p000", "tracking.png"))
        md = self.read(os.path.join(d, "report.md"))
        self.assertIn("](stability_map.png)", md)
        self.assertIn("Tracking error grows with network.m2s.delay_ms", md)
        self.assertNotIn("grows with dds.qos", md)
        self.assertIn("failed", md)
        for p in ("p000", "p001", "p002", "p003", "p004", "p005"):
            self.assertIn("| %s |" % p, md, "point table lacks " + p)
        self.assertIn("p000/report.md", md)

    def test_sweep_one_axis_no_false_trend(self):
        d = os.path.join(self.tmp, "sweep1")
        rms = [0.01, 0.05, 0.02, 0.04, 0.015]
        write_summary(d, ["delay_ms"], [((10 * i,), r, i != 3, "done") for i, r in enumerate(rms)])
        rc, out, err = run_script(d)
        self.assertEqual(rc, 0, err)
        self.assertPng(os.path.join(d, "rms_vs_delay_ms.png"))
        md = self.read(os.path.join(d, "report.md"))
        self.assertNotIn("grows with", md)
        self.assertIn("No monotone trend of tracking error with delay_ms", md)

    def test_sweep_one_axis_growing(self):
        d = os.path.join(self.tmp, "sweep2")
        write_summary(d, ["delay_ms"], [((v,), 0.001 * 2 ** i, i < 4, "done") for i, v in enumerate((0, 5, 10, 20, 40, 80))])
        rc, out, err = run_script(d)
        self.assertEqual(rc, 0, err)
        self.assertIn("Tracking error grows with delay_ms", self.read(os.path.join(d, "report.md")))

    def test_missing_dir_exit_2(self):
        rc, out, err = run_script(os.path.join(self.tmp, "nope"))
        self.assertEqual(rc, 2)
        self.assertIn("nope", err)

    def test_neither_run_nor_sweep_exit_2(self):
        d = os.path.join(self.tmp, "empty")
        os.makedirs(d)
        rc, out, err = run_script(d)
        self.assertEqual(rc, 2)
        self.assertIn("summary.csv", err)
        self.assertIn("master.csv", err)

    def test_malformed_csv_exit_1(self):
        d = os.path.join(self.tmp, "bad")
        write_run(d)
        path = os.path.join(d, "slave.csv")
        with open(path) as f:
            lines = f.readlines()
        lines[4] = "0.1,garbage,2\n"  # line 5 of the file
        with open(path, "w") as f:
            f.writelines(lines)
        rc, out, err = run_script(d)
        self.assertEqual(rc, 1, err)
        self.assertIn("slave.csv", err)
        self.assertIn("line 5", err)

    def test_malformed_metrics_and_summary_exit_1(self):
        d = os.path.join(self.tmp, "badjson")
        write_run(d)
        with open(os.path.join(d, "metrics.json"), "w") as f:
            f.write('{\n  "scheme": "x",\n  oops\n}\n')
        rc, out, err = run_script(d)
        self.assertEqual(rc, 1, err)
        self.assertIn("metrics.json", err)
        self.assertIn("line 3", err)
        s = os.path.join(self.tmp, "badsweep")
        write_summary(s, ["delay_ms"], [((0,), 0.01, True, "done"), ((10,), 0.02, True, "done")])
        with open(os.path.join(s, "summary.csv"), "a") as f:
            f.write("p002,done,20\n")
        rc, out, err = run_script(s)
        self.assertEqual(rc, 1, err)
        self.assertIn("summary.csv", err)
        self.assertIn("line 4", err)


if __name__ == "__main__":
    suite = unittest.defaultTestLoader.loadTestsFromTestCase(ReportTest)
    result = unittest.TextTestRunner(verbosity=2, stream=sys.stdout).run(suite)
    n, bad = result.testsRun, len(result.failures) + len(result.errors)
    print("teleop_report self-test: %d tests, %d failed -> %s" % (n, bad, "OK" if result.wasSuccessful() else "FAILED"))
    sys.exit(0 if result.wasSuccessful() else 1)
