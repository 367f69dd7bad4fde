#!/usr/bin/env python3
"""The team strategy's variants against sharing on the paper scenario (issue 17).

Runs `uavwarp run configs/paper.toml` for every variant, UAV count and seed (the target-free
twin once per count and seed, its MNT handed to every variant through metrics.mnt), and prints
per point the mean and 95% interval (Student t) of ASC, n*ASC, the time to 50% and 90% of the
total utility, the mean number of UAVs per consumed target and the Contract Net counts.

  model/uav/experiments/team_study.py BUILD/uavwarp OUT [--counts 20,50,100] [--seeds 10]
      [--jobs 2] [--no-nj]
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, '..', '..', '..', 'configs', 'paper.toml')

VARIANTS = {
    'sharing': ['uav.strategy="sharing"'],
    'sharing+exchange': ['uav.strategy="sharing"', 'uav.exchange_on_meeting=true'],
    'team': ['uav.strategy="team"'],
    'team distance': ['uav.strategy="team"', 'team.award="distance"'],
    'team leader_bids': ['uav.strategy="team"', 'team.leader_bids=true'],
    'team k=2': ['uav.strategy="team"', 'team.max_uavs_per_target=2'],
    'team k=3': ['uav.strategy="team"', 'team.max_uavs_per_target=3'],
    'team leveled': ['uav.strategy="team"', 'team.commitment="leveled"'],
    'team+exchange': ['uav.strategy="team"', 'uav.exchange_on_meeting=true'],
}
# Student t quantiles (two-sided 95%) by degrees of freedom.
T95 = {1: 12.71, 2: 4.30, 3: 3.18, 4: 2.78, 5: 2.57, 6: 2.45, 7: 2.36, 8: 2.31, 9: 2.26,
       10: 2.23, 14: 2.14, 19: 2.09, 29: 2.05}


def ci(xs):
    if len(xs) < 2:
        return statistics.fmean(xs), 0.0
    df = len(xs) - 1
    t = T95.get(df, 1.96 if df > 29 else T95[max(k for k in T95 if k <= df)])
    return statistics.fmean(xs), t * statistics.stdev(xs) / math.sqrt(len(xs))


def run(exe, out, sets):
    done = os.path.join(out, 'metrics.json')
    if os.path.exists(done):  # kept from an interrupted study
        with open(done) as f:
            return json.load(f)
    os.makedirs(out, exist_ok=True)
    cmd = ['nice', '-n', '10', exe, 'run', PAPER, '--out', out, '--set', 'output.trajectory=false']
    for s in sets:
        cmd += ['--set', s]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, 'metrics.json')) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('exe')
    ap.add_argument('out')
    ap.add_argument('--counts', default='20,50,100')
    ap.add_argument('--seeds', type=int, default=10)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--no-nj', action='store_true', help='targets.count_uavs=false (Figure 7)')
    ap.add_argument('--variants', default=','.join(VARIANTS))
    a = ap.parse_args()
    counts = [int(c) for c in a.counts.split(',')]
    variants = a.variants.split(',')
    common = ['targets.count_uavs=false'] if a.no_nj else []
    seeds = range(1, a.seeds + 1)
    with ThreadPoolExecutor(a.jobs) as pool:
        twins = {(n, s): pool.submit(run, a.exe, f'{a.out}/twin-{n}-{s}',
                                     common + [f'uav.count={n}', f'run.seed={s}', 'targets.count=0'])
                 for n in counts for s in seeds}
        mnt = {k: f.result()['mnt_seconds'] for k, f in twins.items()}
        jobs = {(v, n, s): pool.submit(
            run, a.exe, f'{a.out}/{v.replace(" ", "_")}-{n}-{s}',
            common + VARIANTS[v] + [f'uav.count={n}', f'run.seed={s}', f'metrics.mnt={mnt[(n, s)]!r}'])
            for v in variants for n in counts for s in seeds}
        res = {k: f.result() for k, f in jobs.items()}
    rows = []
    for n in counts:
        for v in variants:
            ms = [res[(v, n, s)] for s in seeds]
            def stat(key, f=lambda m, k: m[k]):
                xs = [f(m, key) for m in ms if f(m, key) is not None]
                return ci(xs) if xs else (float('nan'), 0.0)
            asc = stat('asc_seconds')
            nasc = stat('asc_seconds', lambda m, k: m[k] * n)
            t50 = stat('time_to_50pct_utility')
            t90 = stat('time_to_90pct_utility')
            upt = stat('mean_uavs_per_target')
            cnp = {k: statistics.fmean(m['contract_net'][k] for m in ms)
                   for k in ms[0]['contract_net']}
            rows.append((n, v, asc, nasc, t50, t90, upt, cnp))
            print(f'{n:4d} {v:18s} ASC {asc[0]:7.1f} ± {asc[1]:5.1f}  n·ASC {nasc[0]:8.0f} ± {nasc[1]:6.0f}'
                  f'  t50 {t50[0]:6.0f} ± {t50[1]:4.0f}  t90 {t90[0]:6.0f} ± {t90[1]:4.0f}'
                  f'  UAVs/target {upt[0]:.3f}  ' +
                  ' '.join(f'{k}={c:.1f}' for k, c in cnp.items()), flush=True)
    with open(os.path.join(a.out, 'study.json'), 'w') as f:
        json.dump([{'uavs': n, 'variant': v, 'asc': asc, 'n_asc': nasc, 't50': t50, 't90': t90,
                    'uavs_per_target': upt, 'contract_net': cnp}
                   for n, v, asc, nasc, t50, t90, upt, cnp in rows], f, indent=1)


if __name__ == '__main__':
    sys.exit(main())
