# J_fresh_anchor_nstep3: G's settings with fresh plain critics under the pre-trained actor and
# temperature: the control for I (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_J_fresh_anchor_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
initial_agent_critics: false
seed: 0
