# L_mean_anchor03_nstep3: K with the pull at weight 0.3 (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_L_mean_anchor03_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
