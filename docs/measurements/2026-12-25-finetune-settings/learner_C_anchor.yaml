# C_anchor: the actor pulled towards the pre-trained policy, weight 1 decaying to 0 over 1100 episodes (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_C_anchor.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
