# A_shipped: Table VI alone, configs/sac/finetune.yaml as shipped before 2026-12-25 (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_A_shipped.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
seed: 0
