#!/usr/bin/env python3
"""Per-terrain geometric means of APE and RPE ratios against a reference column.

    ratio_table.py ROOT REF_SUFFIX:REF_PRESET [SUFFIX:PRESET ...]

ROOT holds one vikd_run output per sequence, ROOT/<sequence>[@<suffix>]/<name>/<preset>/
metrics.json (the layout of scripts/run_multiseed.sh and scripts/oracle_sweep.sh); an empty
suffix is the run without '@'. The reference column shows its own APE / RPE geometric means [m];
every other column APE ratio (largest single-sequence APE ratio) / RPE ratio. A sequence where
either run is missing counts as failed in that column and is named in the cell, never dropped
silently. Standard library only.
"""
import glob
import json
import math
import os
import sys


def metric(root, sequence, suffix, preset):
    d = os.path.join(root, sequence + ('@' + suffix if suffix else ''))
    found = glob.glob(os.path.join(d, '*', preset, 'metrics.json'))
    if not found:
        return None
    with open(found[0]) as f:
        m = json.load(f)
    return m['ape']['rmse'], m['rpe']['rmse']


def gmean(values):
    return math.exp(sum(math.log(v) for v in values) / len(values))


def cell(root, seqs, ref, col, is_ref):
    pairs = [(metric(root, s, *col), metric(root, s, *ref)) for s in seqs]
    ok = [(v, r) for v, r in pairs if v and r and min(v + r) > 0]
    failed = [s for s, (v, r) in zip(seqs, pairs) if not (v and r and min(v + r) > 0)]
    note = ' [failed: %s]' % ', '.join(failed) if failed else ''
    if not ok:
        return 'all failed: ' + ', '.join(failed)
    if is_ref:
        text = '%.3f / %.3f' % (gmean([v[0] for v, _ in ok]), gmean([v[1] for v, _ in ok]))
    else:
        text = '%.2f (%.2f) / %.2f' % (gmean([v[0] / r[0] for v, r in ok]),
                                       max(v[0] / r[0] for v, r in ok),
                                       gmean([v[1] / r[1] for v, r in ok]))
    return text + note


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    root = argv[1]
    cols = [tuple(a.split(':', 1)) for a in argv[2:]]
    if any(len(c) != 2 for c in cols):
        print('ratio_table.py: columns are SUFFIX:PRESET', file=sys.stderr)
        return 2
    seqs = sorted(os.path.basename(p) for p in glob.glob(os.path.join(root, '*'))
                  if os.path.isdir(p) and '@' not in os.path.basename(p))
    terrains = {}
    for s in seqs:
        terrains.setdefault(s.split('_')[0], []).append(s)
    print('| terrain | ' + ' | '.join('%s %s' % (c[0] or 'base', c[1]) for c in cols) + ' |')
    print('|---' * (len(cols) + 1) + '|')
    for t, ss in terrains.items():
        row = [cell(root, ss, cols[0], c, i == 0) for i, c in enumerate(cols)]
        print('| %s (%d) | ' % (t, len(ss)) + ' | '.join(row) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
