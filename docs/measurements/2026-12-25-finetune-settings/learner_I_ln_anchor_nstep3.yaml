# I_ln_anchor_nstep3: G's settings with fresh layer-norm critics under the pre-trained actor and
# temperature (finetune_probe --learner this file).
task_file: ../../../configs/hitting_task/task.yaml
sac_file: sac_I_ln_anchor_nstep3.yaml
initial_agent: ../../../configs/policy/pretrained_nominal_agent.ckpt
initial_agent_critics: false
seed: 0
