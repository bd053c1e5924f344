# C2_anchor_hold: the actor pulled towards the pre-trained policy, weight 1 throughout (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_C2_anchor_hold.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
