# K_mean_anchor_nstep3: G with the pull on the mean action, not the sampled one (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_K_mean_anchor_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
