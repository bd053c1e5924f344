# D_nstep3: 3-step targets (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_D_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
