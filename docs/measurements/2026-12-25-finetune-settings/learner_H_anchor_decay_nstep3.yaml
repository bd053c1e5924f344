# H_anchor_decay_nstep3: 3-step targets and an anchor of weight 1 decaying to 0.25 over the first 600 episodes (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_H_anchor_decay_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
