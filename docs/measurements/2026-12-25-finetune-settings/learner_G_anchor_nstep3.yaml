# G_anchor_nstep3: weight-1 anchor throughout and 3-step targets (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_G_anchor_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
