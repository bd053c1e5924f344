# B_critic4: four critic steps per actor step (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_B_critic4.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
