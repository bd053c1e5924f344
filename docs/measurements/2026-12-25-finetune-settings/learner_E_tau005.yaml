# E_tau005: tau 0.005 (the anchors' critic rate) (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_E_tau005.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
