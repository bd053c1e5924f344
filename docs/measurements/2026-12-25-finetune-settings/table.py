#!/usr/bin/env python3
"""Pooled evaluation success per setting (seeds pooled), 95% Wilson intervals, from the runs'
evaluations.csv (finetune_probe --run-dir)."""
import csv, glob, math, os, sys, collections
def wilson(k, n, z=1.96):
    if n == 0: return (float('nan'),) * 3
    p = k / n; d = 1 + z*z/n; c = (p + z*z/(2*n)) / d; h = z*math.sqrt(p*(1-p)/n + z*z/(4*n*n)) / d
    return p, c - h, c + h
root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), 'runs')
groups = collections.defaultdict(dict)
# The probe queue's folders (PROFILE/RUN/run/evaluations.csv, finished ones with a `done` file)
# or this folder's copies (runs/PROFILE/RUN/evaluations.csv).
files = sorted(glob.glob(f'{root}/*/*/run/evaluations.csv')) or sorted(glob.glob(f'{root}/*/*/evaluations.csv'))
for f in files:
    queue = f.endswith('/run/evaluations.csv')
    parts = f.split('/')
    run, prof = (parts[-3], parts[-4]) if queue else (parts[-2], parts[-3])
    setting, seed = run.rsplit('_s', 1)
    if queue and not os.path.exists(os.path.join(os.path.dirname(os.path.dirname(f)), 'done')): continue
    rows = list(csv.DictReader(open(f)))
    groups[(prof, setting)][seed] = rows
labels = {'A_shipped': 'A: Table VI alone (shipped before)', 'B_critic4': 'B: 4 critic steps per actor step',
  'C_anchor': 'C: pull 1 -> 0 over 1100 episodes', 'C2_anchor_hold': 'C2: pull 1 held',
  'D_nstep3': 'D: 3-step targets', 'E_tau005': 'E: tau 0.005', 'F_anchor_critic4': 'F: pull 1 held + 4 critic steps',
  'G_anchor_nstep3': '**G: pull 1 held + 3-step targets (shipped)**', 'H_anchor_decay_nstep3': 'H: pull 1 -> 0.25 over 700 episodes + 3-step',
  'I_ln_anchor_nstep3': 'I: G with fresh layer-norm critics',
  'K_mean_anchor_nstep3': 'K: G with the pull on the mean action'}
print('| profile | setting | seeds | 0 | 200 | 400 | 600 | 800 | 1000 | largest constraint; evaluation episodes above 1e-4 | per seed |')
print('|---|---|---|---|---|---|---|---|---|---|---|')
order = list(labels)
for (prof, setting), seeds in sorted(groups.items(), key=lambda kv: (['real_world', 'large_gap', 'nominal'].index(kv[0][0]), order.index(kv[0][1]) if kv[0][1] in order else 99)):
    pts = sorted({int(r['finetune_episodes']) for rows in seeds.values() for r in rows})
    cells = []
    worst = -1e9; viol = 0; n_eps = 0
    for p in pts:
        k = n = 0
        for rows in seeds.values():
            for r in rows:
                if int(r['finetune_episodes']) == p:
                    k += round(float(r['success_rate_truth']) * int(r['episodes'])); n += int(r['episodes'])
                    worst = max(worst, float(r['max_constraint'])); viol += int(r['violation_episodes']); n_eps += int(r['episodes'])
        s, lo, hi = wilson(k, n)
        cells.append(f'{s:.3f} [{lo:.2f}, {hi:.2f}]')
    per_seed = '; '.join(f"s{sd}: " + ' '.join(f"{float(r['success_rate_truth']):.2f}" for r in rows) for sd, rows in sorted(seeds.items()))
    print(f'| {prof} | {labels.get(setting, setting)} | {len(seeds)} | ' + ' | '.join(cells) + f' | {worst:+.2e}; {viol} of {n_eps} | {per_seed} |')
