#!/usr/bin/env python3
"""Re-computes bench-view's statistics from its per-sample dump, independently of the C++ code.

    bench_view_check.py DUMP.csv BENCH_OUTPUT

DUMP.csv is `bench-view --dump`; BENCH_OUTPUT holds the bench's stdout with its `--json` line.
From the samples alone (plain Python, no numpy) it recomputes: the pairs left out by the steal
rule, each arm's pooled p50 / p99 over the kept pairs (linear interpolation between closest ranks,
NumPy's default), the pooled p99 ratio, the per-pair p99 ratios' median, and the paired bootstrap
90 % interval drawn with SplitMix64 in the documented order (docs/benchmarks.md), and compares each
with the JSON line. Exit 0 when every figure agrees (relative 1e-9), 1 otherwise.
"""
import json
import math
import sys

MASK = (1 << 64) - 1


def splitmix64(seed):
    state = seed
    while True:
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        yield z ^ (z >> 31)


def percentile(values, q):
    v = sorted(x for x in values if not math.isnan(x))
    if not v:
        return math.nan
    h = (len(v) - 1) * q
    lo = math.floor(h)
    hi = min(lo + 1, len(v) - 1)
    frac = h - lo
    if frac == 0.0:
        return v[lo]
    return v[lo] * (1.0 - frac) + v[hi] * frac


def read_dump(path):
    header, pairs = None, {}
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                header = line
                continue
            if line.startswith("pair,"):
                continue
            p, arm, ex, steal, lat = line.rstrip("\n").split(",")
            d = pairs.setdefault(int(p), {"with": [], "without": [], "steal": {}, "excluded": ex == "1"})
            d[arm].append(float(lat))
            d["steal"][arm] = float(steal)
    words = header.replace(",", "").split()
    resamples = int(words[words.index("resamples") + 1])
    seed = int(words[words.index("seed") + 1])
    max_steal = float(words[words.index("max_steal_ms") + 1])
    return pairs, resamples, seed, max_steal


def json_line(path):
    last = None
    with open(path) as f:
        for line in f:
            if line.startswith("{"):
                last = json.loads(line)
    return last


def main():
    pairs, resamples, seed, max_steal = read_dump(sys.argv[1])
    j = json_line(sys.argv[2])
    # The exclusion rule, applied to both arms of a pair.
    kept = []
    for p in sorted(pairs):
        d = pairs[p]
        out = max_steal >= 0 and not (d["steal"]["with"] <= max_steal and d["steal"]["without"] <= max_steal)
        if out != d["excluded"]:
            print(f"pair {p}: the dump says excluded={d['excluded']}, the rule says {out}")
            return 1
        if not out:
            kept.append(d)
    if not kept:
        ok = j["ratio"]["p99"] is None and j["project"]["pairs"] == 0
        print(f"no pair kept of {len(pairs)}: the bench's ratio is {j['ratio']['p99']} {'ok' if ok else 'DIFFERENT'}")
        return 0 if ok else 1
    w_all = [x for d in kept for x in d["with"]]
    b_all = [x for d in kept for x in d["without"]]
    est = percentile(w_all, 0.99) / percentile(b_all, 0.99)
    pair_ratios = [percentile(d["with"], 0.99) / percentile(d["without"], 0.99) for d in kept]
    k = len(kept)
    rng = splitmix64(seed)
    ratios = []
    for _ in range(resamples):
        picks = [next(rng) % k for _ in range(k)]
        den = percentile([x for i in picks for x in kept[i]["without"]], 0.99)
        if den > 0:
            ratios.append(percentile([x for i in picks for x in kept[i]["with"]], 0.99) / den)
    mine = {
        "project.p99_us": percentile(w_all, 0.99),
        "baseline.p99_us": percentile(b_all, 0.99),
        "project.p50_us": percentile(w_all, 0.5),
        "baseline.p50_us": percentile(b_all, 0.5),
        "ratio.p99": est,
        "ratio.p99_ci90_lo": percentile(ratios, 0.05),
        "ratio.p99_ci90_hi": percentile(ratios, 0.95),
        "ratio.p99_pair_median": percentile(pair_ratios, 0.5),
        "project.pairs": float(k),
        "project.pairs_excluded": float(len(pairs) - k),
    }
    bad = 0
    for key, value in mine.items():
        side, name = key.split(".")
        theirs = j[side][name]
        ok = theirs is not None and math.isclose(value, float(theirs), rel_tol=1e-9, abs_tol=1e-12)
        bad += not ok
        print(f"{key:26s} bench {theirs!s:>22s}  python {value:<22.17g} {'ok' if ok else 'DIFFERENT'}")
    print(f"{k} pairs kept of {len(pairs)}, {len(ratios)} resampled ratios")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
