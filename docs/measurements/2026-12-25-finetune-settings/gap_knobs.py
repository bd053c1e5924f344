#!/usr/bin/env python3
"""The shipped policy on a variant of the real-world profile (the large-gap profile's knobs).
usage: eval.py NAME key=value ... ; keys are profile paths like puck.mallet_restitution."""
import os, subprocess, sys, yaml, re, shutil
src = os.path.abspath(os.path.join(os.path.dirname(__file__), '../../..'))
name, kv = sys.argv[1], sys.argv[2:]
d = os.path.join(os.environ.get('GAP_DIR', '/tmp/gap_knobs'), name)
os.makedirs(d + '/sim', exist_ok=True)
for f in ['driver.yaml', 'camera.yaml', 'pa10.yaml', 'nominal.yaml']:
    shutil.copy(f'{src}/configs/sim/{f}', d + '/sim/')
prof = yaml.safe_load(open(f'{src}/configs/sim/real_world.yaml'))
for item in kv:
    k, v = item.split('=')
    node = prof
    ks = k.split('.')
    for p in ks[:-1]: node = node.setdefault(p, {})
    node[ks[-1]] = yaml.safe_load(v)
prof['name'] = 'gap'
yaml.safe_dump(prof, open(d + '/sim/gap.yaml', 'w'))
task = open(f'{src}/configs/hitting_task/task.yaml').read()
task = re.sub(r'^sim_config_dir: \S+', f'sim_config_dir: {d}/sim', task, flags=re.M)
task = re.sub(r'^safety_config: \S+', f'safety_config: {src}/configs/safety/safety.yaml', task, flags=re.M)
open(d + '/task.yaml', 'w').write(task)
open(d + '/learner.yaml', 'w').write(f'task_file: {d}/task.yaml\nsac_file: {src}/configs/sac/finetune.yaml\n'
                                     f'initial_agent: {src}/configs/policy/pretrained_nominal_agent.ckpt\nseed: 0\n')
n = os.environ.get('EVAL_N', '200')
out = subprocess.run([f'{src}/build/bin/finetune_probe', '--profile', 'gap', '--puck-observation', 'camera',
                      '--collect', '0', '--value-batches', '0', '--finetune', '0', '--eval-episodes', n,
                      '--learner', d + '/learner.yaml'], capture_output=True, text=True)
line = [l for l in out.stdout.splitlines() if l.startswith('evaluation')]
print(name, ' '.join(kv), '->', line[0] if line else out.stdout[-500:] + out.stderr[-500:])
