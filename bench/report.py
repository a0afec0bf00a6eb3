#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""bench/report.py - BENCHMARKS.md from the outputs of bench/run.sh.

    python3 bench/report.py [RESULTS_DIR] > BENCHMARKS.md     (default build-bench/results)

Reads what bench/run.sh wrote into RESULTS_DIR (machine.txt, solve_time*.txt,
callgrind.EIGEN.N.SEED.out and .log, bench*.md, accuracy.md, and peers.md, speed.md,
realbench.json, icount.md when the peers' venv was there) and the two pages the port
scripts regenerate (ports/cortex-m/ICOUNT.md, FOOTPRINT.md). Python 3 standard library
only; callgrind_annotate (valgrind) for the instruction counts. Every number on the page
comes from those files: nothing here is typed in by hand but the cost targets and the
prose that says what they mean. A section whose input is missing is left out, and the
page says which.
"""

from __future__ import annotations

import json
import os
import re
import statistics
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# What each stage of the driver costs: the inclusive cost of the functions that run it
# (summed when several). A function the build does not have shows as "—", so a renamed
# stage is seen, not read as free. The LM's line includes the finish's sums and the
# jackknife, which are also shown alone.
STAGES = [
    ('LMedS, local optimisation included', ['flowcal_lmeds']),
    ('  of which local optimisation', ['local_opt']),
    ('J1 + IRLS steps, both starts', ['flowcal_fit']),
    ('closed form / focal grid', ['flowcal_seed']),
    ('Levenberg-Marquardt: starts, finish, AUTO, sigma', ['flowcal_refine']),
    ('  of which the finish: cell sums, block jackknife, covariance',
     ['flowcal_uncertainty']),
]

# The eigen-solvers bench/run.sh puts behind flowcal_eigen9(): (results key, label)
EIGEN = [
    ('jacobi', 'Jacobi (`jacobi.c`, the default)'),
    ('lapacke', 'LAPACKE dsyevr (`-DFLOWCAL_EIGENSOLVER=lapacke`)'),
    ('eigen', 'Eigen SelfAdjointEigenSolver (bench only)'),
]

# peers.py's method names, shortened for the tables' rows
METHOD_LABELS = {
    'flowcal (robust)': 'flowcal, defaults',
    'flowcal (robust=0)': 'flowcal, robust = 0',
    'flowcal (robust, model = fixed focal)': 'flowcal, fixed focal',
    'flowcal (robust, refine = 0)': 'flowcal, refine = 0',
    'poselib shared-focal (default RANSAC)': 'PoseLib shared-focal, default RANSAC',
    'poselib shared-focal (iterations 20..100)': 'PoseLib shared-focal, 20..100 iterations',
    'OpenCV FM_LMEDS + Bougnoux': 'OpenCV LMedS + Bougnoux',
    'OpenCV USAC_MAGSAC + Bougnoux': 'OpenCV MAGSAC + Bougnoux',
}


def read(path):
    try:
        with open(path, encoding='utf-8') as f:
            return f.read()
    except OSError:
        return None


def git(*args):
    try:
        return subprocess.run(['git', '-C', REPO] + list(args), capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ''


def callgrind(path):
    """{function: inclusive Ir} from one callgrind output (callgrind_annotate
    --inclusive=yes), or None."""
    try:
        out = subprocess.run(['callgrind_annotate', '--inclusive=yes', path],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    cost = {}
    # the summary only: the annotated sources after it repeat costs per call site. A
    # function can stand there twice, under its source path as given and as found (the
    # object named or not): its cost is the larger.
    for line in out.split('-- Auto-annotated source')[0].splitlines():
        m = re.match(r'\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*)$', line)
        if not m or 'PROGRAM TOTALS' in m.group(2):
            continue
        fm = re.search(r':([A-Za-z_0-9.]+)( \[|$)', m.group(2))
        if fm is None:
            continue
        fn = fm.group(1).split('.')[0]
        cost[fn] = max(cost.get(fn, 0), int(m.group(1).replace(',', '')))
    return cost if 'flowcal_solve' in cost else None


def icounts(results, eigen='jacobi'):
    """{n: (mean total, {stage label: mean inclusive or None}, runs)} over the seeds
    bench/run.sh ran for one eigen-solver."""
    by_n = {}
    for name in sorted(os.listdir(results)):
        m = re.match(r'callgrind\.%s\.(\d+)\.(\d+)\.out$' % eigen, name)
        if not m:
            continue
        r = callgrind(os.path.join(results, name))
        if r is not None:
            by_n.setdefault(int(m.group(1)), []).append(r)
    out = {}
    for n, runs in by_n.items():
        tot = statistics.mean(r['flowcal_solve'] for r in runs)
        fns = {}
        for label, names in STAGES:
            have = [x for x in names if any(x in r for r in runs)]
            fns[label] = (statistics.mean(sum(r.get(x, 0) for x in have) for r in runs)
                          if have else None)
        out[n] = (tot, fns, len(runs))
    return out


def answers(results, eigen):
    """{(n, seed): 'status f = ...'} from the --callgrind-one logs of one eigen-solver."""
    out = {}
    for name in os.listdir(results):
        m = re.match(r'callgrind\.%s\.(\d+)\.(\d+)\.log$' % eigen, name)
        if not m:
            continue
        a = re.search(r'status (\S+) f = (\S+)', read(os.path.join(results, name)) or '')
        if a:
            out[(int(m.group(1)), int(m.group(2)))] = a.group(0)
    return out


def solve_times(text):
    """{n: microseconds per point} from flowcal_solve_time's lines: the median of the
    runs of each n (bench/run.sh makes 3: single runs on a shared machine differ by up to
    45% at unchanged instruction counts)."""
    runs = {}
    for m in re.finditer(r'n = (\d+): ([\d.]+) us per point', text or ''):
        runs.setdefault(int(m.group(1)), []).append(float(m.group(2)))
    return {n: sorted(v)[len(v) // 2] for n, v in runs.items()}


def md_tables(text):
    """(heading, header cells, rows of cells) of each markdown table in text."""
    tables, head, rows, heading = [], None, [], ''
    for line in (text or '').splitlines() + ['']:
        if line.startswith('#'):
            heading = line.lstrip('#').strip()
        if line.startswith('|'):
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            if head is None:
                head = cells
            elif not set(''.join(cells)) <= set('-: '):
                rows.append(cells)
        elif head is not None:
            tables.append((heading, head, rows))
            head, rows = None, []
    return tables


def section_text(text, start):
    """The lines of a markdown section whose heading starts with `start`, up to the next
    heading, without the heading itself."""
    out, on = [], False
    for line in (text or '').splitlines():
        if line.startswith('#'):
            if on:
                break
            on = line.lstrip('#').strip().startswith(start)
            continue
        if on:
            out.append(line)
    return '\n'.join(out).strip()


def peer_speed(text):
    """[(scenario heading, flowcal ms, poselib 20..100 ms)] from peers.py's tables."""
    out = []
    for heading, head, rows in md_tables(text):
        if 'median ms / call' not in head:
            continue
        k = head.index('median ms / call')
        ms = {r[0]: float(r[k]) for r in rows if len(r) > k}
        fc = ms.get('flowcal (robust)')
        pl = ms.get('poselib shared-focal (iterations 20..100)')
        if fc is not None and pl is not None:
            out.append((heading, fc, pl))
    return out


def peer_scenarios(text):
    """[(name, parameters, {method: row dict})] from peers.py's markdown, in order."""
    out = []
    for heading, head, rows in md_tables(text):
        if 'median ms / call' not in head:
            continue
        m = re.match(r'(.*?) \((.*)\)$', heading)
        name, params = (m.group(1), m.group(2)) if m else (heading, '')
        col = {h: i for i, h in enumerate(head)}
        table = {}
        for r in rows:
            def num(h):
                try:
                    return float(r[col[h]].rstrip('%'))
                except (KeyError, IndexError, ValueError):
                    return float('nan')
            table[r[0]] = dict(med_inf=num('median abs focal err (failed = inf)'),
                               rms=num('RMS focal err (non-failed)'),
                               fail=num('failure rate'), ms=num('median ms / call'),
                               med=num('median abs focal err (non-failed)'))
        out.append((name, params, table))
    return out


def peer_statuses(text):
    """The statuses of flowcal's defaults per scenario, in order, from peers.py's
    'flowcal (robust) statuses: ok 70, ...' lines."""
    out = []
    for block in (text or '').split('\n### ')[1:]:
        m = re.search(r'^flowcal \(robust\) statuses: (.*)$', block, re.M)
        out.append(m.group(1) if m else '')
    return out


def peer_icount(text):
    """{method: [Ir per call in M, one per seed]} from tools/peers/icount.sh's table."""
    out = {}
    for _, head, rows in md_tables(text):
        if 'Ir per call (M)' not in head:
            continue
        k = head.index('Ir per call (M)')
        for r in rows:
            try:
                out.setdefault(r[0], []).append(float(r[k]))
            except (IndexError, ValueError):
                pass
    return out


def m4f(icount_md):
    """(median self-calibration instructions, commit) from ICOUNT.md's summary table
    (min | median | max per configuration)."""
    summary = (icount_md or '').split('## Summary')[-1] if '## Summary' in (icount_md or '') else ''
    m = re.search(r'\| m4f-float-O2 \| (\d+) \| (\d+) \| (\d+) \|', summary)
    at = re.search(r'at ([0-9a-f]{7,})', icount_md or '')
    return (int(m.group(2)), at.group(1) if at else '?') if m else (None, None)


def footprint(fp_md):
    """(stack bytes, libflowcal's linked .text + .rodata in solve_probe.elf, commit) of
    the m4f-Os section: what a firmware carries, not the objects it does not link."""
    sec = (fp_md or '').split('## m4f-O2')[0]
    st = re.search(r'Worst-case stack of `flowcal_solve`: \*\*(\d+) bytes\*\*', sec)
    tot = re.search(r'\| libflowcal \| (\d+) \| (\d+) \|', sec)
    at = re.search(r'`([0-9a-f]{7,}[^`]*)`', fp_md or '')
    return (int(st.group(1)) if st else None,
            (int(tot.group(1)) + int(tot.group(2))) if tot else None,
            at.group(1) if at else '?')


def met(ok):
    return 'yes' if ok else 'no'


def realbench_rows(rb):
    """Markdown rows: group, defaults, fixed focal, PoseLib from realbench's JSON."""
    rows = []
    for key, g in rb.get('groups', {}).items():
        s = g.get('summary', {})

        def cell(method):
            m = s.get(method)
            if not m or m.get('median_f_err_answers') is None:
                return '—'
            txt = '%.1f%% (%s/%s)' % (100 * m['median_f_err_answers'], m.get('answered'),
                                      m.get('total'))
            if m.get('within_3sigma') is not None:
                txt += ', %.0f%% within 3σ' % (100 * m['within_3sigma'])
            if m.get('wrong_basin'):
                txt += ', %d wrong basin%s' % (m['wrong_basin'],
                                               's' if m['wrong_basin'] > 1 else '')
            return txt
        title = g.get('title', key).split('(')[0].strip()
        rows.append('| %s | %s | %s | %s |' % (title, cell('default'), cell('fixed-focal'),
                                               cell('poselib')))
    return rows


def targets(p, times, speed, m4f_med, m4f_at, stack, fp_at, code):
    p('## Cost targets\n')
    p('What the library is held to on a host and on a Cortex-M4F, and where each stands.\n')
    p('| target | now | met? |')
    p('|---|---|---|')
    for n in (1000, 10000):
        t = times.get(n)
        p('| host ≤ 1.0 µs per point at n = %d | %s | %s |'
          % (n, '%.2f µs (CPU time, median of 3 runs of 20 scenes)' % t if t else
             'not run', met(t is not None and t <= 1)))
    if times:
        # flat: the largest per-point cost from 10^3 to 10^5 within 1.5x the smallest
        big = [times[k] for k in times if 1000 <= k <= 100000]
        ratio = max(big) / min(big) if len(big) > 1 else float('nan')
        p('| per-point cost flat from 10³ to 10⁵ (within 1.5×) | %s (%.2f×) | %s |'
          % (', '.join('%.2f µs at %d' % (times[k], k) for k in sorted(times)), ratio,
             met(1000 in times and 100000 in times and ratio <= 1.5)))
    for heading, fc, pl in speed:
        nm = re.search(r'n = \d+', heading)
        p('| ≥ 4× faster than PoseLib shared-focal (20..100 iterations), %s, 25%% outliers | '
          'flowcal %.2f ms, PoseLib %.2f ms per call (Python, one run, same flows): %.2f× '
          '| %s |' % (nm.group(0) if nm else heading, fc, pl, pl / fc, met(pl / fc >= 4)))
    if not speed:
        p('| ≥ 4× faster than PoseLib shared-focal at n = 200 and 2000 | not run (no '
          'peers venv) | no |')
    p('| M4F ≤ 1.5 M instructions at n = 200, 25%% outliers | %s | %s |'
      % ('%.2f M median of 12 scenes (ICOUNT.md, at %s)' % (m4f_med / 1e6, m4f_at)
         if m4f_med else 'ICOUNT.md not found',
         met(m4f_med is not None and m4f_med <= 1.5e6)))
    p('| stack of `flowcal_solve` ≤ 512 B | %s | %s |'
      % ('%d B, M4F float -Os (FOOTPRINT.md, at %s)' % (stack, fp_at)
         if stack else 'FOOTPRINT.md not found', met(stack is not None and stack <= 512)))
    p('| library code ≤ 12 KiB at -Os | %s | %s |'
      % ('%.1f KiB linked by a solve (.text + .rodata; FOOTPRINT.md, m4f-Os)' % (code / 1024)
         if code else 'FOOTPRINT.md not found',
         met(code is not None and code <= 12 * 1024)))
    p('')


def frame_rate(p, results):
    """The frame-rate ego-motion targets: M4F instructions per model (ICOUNT.md), the
    M4F code per configuration (FOOTPRINT.md's summary), the host against PoseLib's
    calibrated relative pose (egomotion.md, tools/peers/egomotion.py) and real flow
    (gyro_study.md, tools/flow/gyro_study.py's row "none"). False when none is there."""
    ic = read(os.path.join(REPO, 'ports', 'cortex-m', 'ICOUNT.md')) or ''
    fp = read(os.path.join(REPO, 'FOOTPRINT.md')) or ''
    eg = read(os.path.join(results, 'egomotion.md')) or ''
    gs = read(os.path.join(results, 'gyro_study.md')) or ''
    model = re.search(r'\| m4f-float-O2 \| (\d+|-) \| (\d+) \| (\d+) \|', ic)
    at = re.search(r'code as of ([0-9a-f]{7,})', ic)
    code = dict((m.group(1), float(m.group(2))) for m in
                re.finditer(r'^\| (m4f-Os[+a-z_]*) \| \d+ \| \d+ \| ([0-9.]+) KiB \|', fp,
                            re.M))
    fp_at = re.search(r'`([0-9a-f]{7,})`', fp)
    if not (model or code or eg or gs):
        return False
    p('## Frame-rate ego-motion targets (known focal, gyro, configurations)\n')
    p('| target | now | met? |')
    p('|---|---|---|')
    src = '(ICOUNT.md, m4f-float-O2, at %s)' % (at.group(1) if at else '?')
    if model:
        sc, kf, gy = model.group(1), int(model.group(2)), int(model.group(3))
        p('| M4F known focal ≤ 1.0 M instructions (median, n = 200, 25%% outliers) | '
          '%.3f M %s | %s |' % (kf / 1e6, src, met(kf <= 1.0e6)))
        p('| M4F gyro-aided ≤ 0.3 M | %.3f M | %s |' % (gy / 1e6, met(gy <= 0.3e6)))
        if sc != '-':
            p('| M4F self-calibration no worse than 4.34 M | %.3f M | %s |'
              % (int(sc) / 1e6, met(int(sc) <= 4.34e6)))
    rows = {}
    for m in re.finditer(r'^\| (\d+) \| ([^|]+?) \| ([0-9.]+)% \| [^|]+ \| ([0-9.]+) \| '
                         r'[^|]+ \| \d+ \| ([0-9.]+) \|', eg, re.M):
        rows.setdefault(int(m.group(1)), {})[m.group(2).strip()] = (
            float(m.group(3)), float(m.group(4)), float(m.group(5)))
    for n in sorted(rows):
        r = rows[n]
        fc = next((v for k, v in r.items() if k.startswith('flowcal') and 'gyro' not in k),
                  None)
        pl = next((v for k, v in r.items() if k.lower().startswith('poselib')), None)
        if fc and pl:
            p('| host known focal ≥ 10× PoseLib `estimate_relative_pose` (RANSAC 20..100), '
              'n = %d, 25%% outliers | %.3f against %.2f ms, %.1f× (`tools/peers/'
              'egomotion.py --trials 100 --gyro`, one run) | %s |'
              % (n, fc[2], pl[2], pl[2] / fc[2], met(pl[2] / fc[2] >= 10)))
            p('| ω and v errors no worse than PoseLib\'s, n = %d | %.1f%% / %.2f° against '
              '%.1f%% / %.2f° | %s |' % (n, fc[0], fc[1], pl[0], pl[1],
                                       met(fc[0] <= pl[0] and fc[1] <= pl[1])))
    real = re.findall(r'^### (\S+) \(\d+ flows\)\n\n(?:.*\n){2}\| none \| - \| (\d+/\d+) \| '
                      r'([0-9.]+)% \| ([0-9.]+) \|', gs, re.M)
    if real:
        # before: the old known-focal path's figures on these flows (8.7% / 10.2 deg,
        # 5.6% / 3.6 deg), to their printed precision
        before = {'tum': (8.75, 10.25), 'tum-rs': (5.75, 3.65)}
        ok = all(g in before and float(o) <= before[g][0] and float(v) <= before[g][1]
                 for g, _, o, v in real)
        p('| real flow: known-focal ω and v no worse than before (TUM 8.7%% / 10.2°, '
          'TUM-RS 5.6%% / 3.6°) | %s (`tools/flow/gyro_study.py`, row "none") | %s |'
          % ('; '.join('%s %s%% / %s°' % (g, o, v) for g, _, o, v in real), met(ok)))
    try:
        with open(os.path.join(results, 'realbench.json')) as fh:
            rbg = json.load(fh).get('groups', {})
    except (OSError, ValueError):
        rbg = {}
    for g in ('tum', 'tum-rs', 'oxford'):
        fs = rbg.get(g, {}).get('focal_summary')
        if fs and fs.get('answered'):
            wo, wv = fs.get('omega_within_3sigma'), fs.get('v_within_3sigma')
            p('| real flow, %s: known-focal ω and v within 3σ in ≥ 90%% of the answers | '
              'ω %.0f%%, v %.0f%% of %d (`tools/flow/realbench.py`, method `focal`) | %s |'
              % (g, 100 * wo, 100 * wv, fs['answered'],
                 met(wo is not None and wv is not None and wo >= 0.9 and wv >= 0.9)))
    for cfg, lim, what in (('m4f-Os+egomotion', 10, 'ego-motion configuration'),
                           ('m4f-Os', 29, 'full configuration')):
        if cfg in code:
            p('| M4F -Os code linked, %s ≤ %d KiB | %.1f KiB (FOOTPRINT.md, %s, at %s) | %s |'
              % (what, lim, code[cfg], cfg, fp_at.group(1) if fp_at else '?',
                 met(code[cfg] <= lim)))
    p('')
    return True


def stages(p, ic):
    p('## x86 instructions per robust solve\n')
    p('`flowcal_bench --callgrind-one N SEED` under callgrind: one `flowcal_solve()` with '
      'the defaults, 25% outliers, 0.1 px noise, mean over the seeds run; inclusive cost '
      'of the functions that run each stage of the driver. The bench\'s scenes zoom by 1% '
      'of f per frame.\n')
    ns = sorted(ic)
    p('| stage | ' + ' | '.join('n = %d' % n for n in ns) + ' |')
    p('|---|' + '---:|' * len(ns))
    p('| **flowcal_solve** | ' + ' | '.join('**%.2f M** (%d seeds)' %
                                            (ic[n][0] / 1e6, ic[n][2]) for n in ns) + ' |')
    for label, names in STAGES:
        cells = []
        for n in ns:
            v = ic[n][1][label]
            cells.append('%.2f M' % (v / 1e6) if v is not None else '—')
        p('| %s (%s) | ' % (label, ', '.join('`%s`' % x for x in names)) +
          ' | '.join(cells) + ' |')
    p('')


def eigen_solvers(p, results):
    bench = read(os.path.join(results, 'bench.md'))
    kern = [t for t in md_tables(bench) if t[0].startswith('9x9 symmetric eigen-solve')]
    per = {v: icounts(results, v) for v, _ in EIGEN}
    tm = {'jacobi': solve_times(read(os.path.join(results, 'solve_time.txt')))}
    for v, _ in EIGEN[1:]:
        tm[v] = solve_times(read(os.path.join(results, 'solve_time_%s.txt' % v)))
    if not kern and not any(per.values()):
        return False
    p('## The 9x9 eigen-solve: Jacobi against LAPACKE and Eigen\n')
    p('Every fit of the pipeline ends in the smallest eigenpair of a 9 × 9 normal matrix. '
      'The library\'s own cyclic Jacobi (`jacobi.c`) needs nothing but C99; '
      '`-DFLOWCAL_EIGENSOLVER=lapacke` puts LAPACK\'s dsyevr behind the same '
      '`flowcal_eigen9()` for hosted builds, and the bench also builds the pipeline with '
      'Eigen\'s fixed-size solver there (`bench/eigen9_pipeline.c`), to show what Jacobi '
      'costs the whole solve.\n')
    if kern:
        heading, head, rows = kern[0]
        p('### The kernel alone (`flowcal_bench`, %s)\n' % heading.split('(')[-1].split(')')[0])
        p(section_text(bench, '9x9 symmetric eigen-solve').split('\n\n')[0] + '\n')
        p('| ' + ' | '.join(head) + ' |')
        p('|---|---|' + '---:|' * (len(head) - 2))
        for r in rows:
            p('| ' + ' | '.join(r) + ' |')
        p('')
    if any(per.values()):
        ref = answers(results, 'jacobi')
        ns = sorted(set(n for v in per.values() for n in v))
        p('### The whole robust solve with each solver\n')
        p('x86 instructions (callgrind, `--callgrind-one`, mean over the seeds), CPU time '
          'per point (`flowcal_solve_time*` over the same 20 scenes, median of 3 runs) and '
          'whether the answers are Jacobi\'s (status and f to the printed 0.001 px, per '
          'seed). The bench\'s reference LAPACK is Debian\'s, not an optimised one.\n')
        p('| eigen-solver | ' + ' | '.join('instructions, n = %d' % n for n in ns) + ' | ' +
          ' | '.join('µs per point, n = %d' % n for n in ns) + ' | answers as Jacobi\'s |')
        p('|---|' + '---:|' * (2 * len(ns)) + '---|')
        for v, label in EIGEN:
            ic = per.get(v, {})
            cells = ['%.2f M' % (ic[n][0] / 1e6) if n in ic else '—' for n in ns]
            cells += ['%.2f' % tm[v][n] if n in tm.get(v, {}) else '—' for n in ns]
            if v == 'jacobi':
                same = '(the reference)'
            else:
                mine = answers(results, v)
                common = [k for k in mine if k in ref]
                same = '%d of %d solves' % (sum(mine[k] == ref[k] for k in common),
                                            len(common))
            p('| %s | %s | %s |' % (label, ' | '.join(cells), same))
        p('')
    return True


def accuracy_cell(r):
    if r['med'] != r['med']:  # nan: every estimate failed
        return '— (%.0f%%)' % r['fail']
    return '%.1f%% (%.0f%%)' % (r['med'], r['fail'])


def method_table(p, methods, sc, cell):
    """One row per method, one column per scenario, cell(row dict) in each."""
    p('| method | ' + ' | '.join('S%d' % (i + 1) for i in range(len(sc))) + ' |')
    p('|---|' + '---:|' * len(sc))
    for m in methods:
        cells = ['—' if table.get(m) is None else cell(table[m]) for _, _, table in sc]
        p('| %s | %s |' % (METHOD_LABELS.get(m, m), ' | '.join(cells)))


def peers(p, text, icount_text):
    sc = peer_scenarios(text)
    if not sc:
        return False
    first = (text or '').splitlines()[0] if text else ''
    methods = []
    for _, _, table in sc:
        for m in table:
            if m not in methods:
                methods.append(m)
    p('## Against OpenCV and PoseLib: synthetic two-view flows (`tools/peers/peers.py`)\n')
    p('The same noisy correspondences for every method: scenes with `tests/scene.c`\'s '
      'parameters, both views synthesised exactly from the true motion at t = ±dt/2, '
      'Gaussian noise on both views\' positions, outliers as random displacements. '
      'flowcal gets the midpoints and the differences / dt; PoseLib '
      '(`estimate_shared_focal_relative_pose`: 6-point shared focal length, LO-RANSAC and '
      'bundle adjustment) and OpenCV (`findFundamentalMat` with FM_LMEDS or USAC_MAGSAC, '
      'then Bougnoux\'s focal lengths, √(f₁f₂)) get the two views. The peers assume one '
      'focal length for both views. A failure is no estimate or |f err| > 50%%. '
      'Time is the median wall time of one Python call, binding included, on one thread. '
      '%s.\n' % first.rstrip('.').replace('poselib', 'PoseLib'))
    p('Scenarios:\n')
    for i, (name, params, _) in enumerate(sc):
        p('- **S%d** %s: %s' % (i + 1, name, params))
    p('')
    p('### Accuracy: median |f err| of the non-failed estimates (failure rate)\n')
    method_table(p, methods, sc, accuracy_cell)
    p('')
    st = peer_statuses(text)
    if st:
        p('A failure of flowcal is a refusal with a status or an answer over 50%% off; the '
          'defaults\' statuses: %s.\n'
          % '; '.join('S%d %s' % (i + 1, st[i]) for i in range(len(st)) if st[i]))
    p('### Speed: median ms per call\n')
    method_table(p, methods, sc, lambda r: '%.2f' % r['ms'])
    p('')
    ir = peer_icount(icount_text)
    if ir:
        p('### Instructions per call (`tools/peers/icount.sh`, `RUN_ICOUNT=1`)\n')
        p('valgrind Ir of a Python process making 4 calls minus one making 1, over 3, so '
          'interpreter start-up, imports and data synthesis cancel out (about ±10% of '
          'interpreter noise); n = 1000, 25% outliers (S4), one row per method, the median '
          'over the seeds run.\n')
        fc = ir.get('flowcal (robust)')
        fcm = statistics.median(fc) if fc else None
        p('| method | Ir per call (median) | seeds | against flowcal |')
        p('|---|---:|---:|---:|')
        for m, v in ir.items():
            med = statistics.median(v)
            p('| %s | %.1f M | %d | %s |' % (METHOD_LABELS.get(m, m), med, len(v),
                                              '%.2f×' % (med / fcm) if fcm else '—'))
        p('')
    return True


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else os.path.join(REPO, 'build-bench',
                                                                  'results')
    head = git('rev-parse', '--short', 'HEAD') or '?'
    # (BENCHMARKS.md itself is being rewritten by this run)
    dirty = ' (with uncommitted changes)' if git('status', '--porcelain', '--', '.',
                                                 ':!BENCHMARKS.md') else ''
    machine = (read(os.path.join(results, 'machine.txt')) or '').splitlines()
    times = solve_times(read(os.path.join(results, 'solve_time.txt')))
    ic = icounts(results)
    speed = peer_speed(read(os.path.join(results, 'speed.md')))
    m4f_med, m4f_at = m4f(read(os.path.join(REPO, 'ports', 'cortex-m', 'ICOUNT.md')))
    stack, code, fp_at = footprint(read(os.path.join(REPO, 'FOOTPRINT.md')))
    acc = read(os.path.join(results, 'accuracy.md'))
    rb_text = read(os.path.join(results, 'realbench.json'))
    left_out = []

    p = print
    p('# Benchmarks: where the targets stand\n')
    p('Generated by `sh bench/run.sh` (which ends with `python3 bench/report.py > '
      'BENCHMARKS.md`) at %s%s. Machine: %s cores, %s; load at the start: %s. '
      'Instruction counts do not depend on the load; times do. Earlier pages are in '
      '`docs/history/`.\n' % (head, dirty, machine[0] if machine else '?',
                             machine[1].split(':', 1)[-1].strip() if len(machine) > 1
                             else '?',
                             machine[2].split('load average:')[-1].strip()
                             if len(machine) > 2 else '?'))
    p('## Commands\n')
    p('```sh\nsh bench/run.sh            # everything below, into build-bench/results\n'
      'RUN_ICOUNT=1 sh bench/run.sh   # also the peers\' instruction counts (~10 min)\n'
      'sh ports/cortex-m/icount.sh > ports/cortex-m/ICOUNT.md   # M4F instructions (QEMU)\n'
      'sh tools/ci/footprint.sh > FOOTPRINT.md                   # code size and stack\n'
      '# one robust solve under callgrind (n = 200 or 1000, 25% outliers, seed 1..7):\n'
      'valgrind --tool=callgrind --collect-atstart=no ./build-bench/flowcal_bench '
      '--callgrind-one 200 4\n'
      './build-bench/flowcal_solve_time 1000 20   # CPU time per point\n'
      'python3 tools/peers/peers.py --trials 100  # against OpenCV and PoseLib\n'
      'python3 tools/peers/peers.py --scenarios 1,15 --methods 0,3 --trials 30  '
      '# the speed target\n'
      'python3 tools/flow/realbench.py --compare tools/flow/realbench_baseline.json\n```\n')
    p('The peers\' Python parts need a venv: `python3 -m venv build-peers/venv && '
      'build-peers/venv/bin/pip install -r tools/peers/requirements.txt ./tools/python`.\n')

    targets(p, times, speed, m4f_med, m4f_at, stack, fp_at, code)
    if not frame_rate(p, results):
        left_out.append('the frame-rate targets (no ICOUNT.md, FOOTPRINT.md or results)')
    if ic:
        stages(p, ic)
    else:
        left_out.append('x86 instructions (no callgrind output)')
    if not eigen_solvers(p, results):
        left_out.append('the eigen-solvers (no bench.md)')
    if not peers(p, read(os.path.join(results, 'peers.md')),
                 read(os.path.join(results, 'icount.md'))):
        left_out.append('OpenCV and PoseLib (no peers venv)')

    if acc:
        p('## Accuracy of the benchmark scenes\n')
        p('`flowcal_bench --accuracy 100`: the bench\'s own scenes (small motion, so many '
          'are refused as `focal_undetermined`, counted as failures). The accuracy tables '
          'that the targets refer to are README.md\'s (test_accuracy) and '
          'docs/tum_results.md.\n')
        p('\n'.join(line for line in acc.splitlines() if not line.startswith('###')).strip())
        p('')
    else:
        left_out.append('the bench scenes\' accuracy')

    if rb_text:
        rb = json.loads(rb_text)
        p('## Real and model-error flow against PoseLib (`tools/flow/realbench.py`)\n')
        p('Median |f err| over the answers (answered count), and the share of answers '
          'within 3σ_f of the truth.\n')
        p('| group | defaults | `--fixed-focal` | PoseLib |')
        p('|---|---|---|---|')
        p('\n'.join(realbench_rows(rb)))
        p('')
    else:
        left_out.append('realbench (no peers venv)')
    if left_out:
        p('Left out of this run: %s.\n' % '; '.join(left_out))


if __name__ == '__main__':
    main()
