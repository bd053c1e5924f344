# airhockey-learner (services/learner): the episodic SAC learner of a campaign.
# Relative paths are from this file's folder.
task_file: ../hitting_task/task.yaml          # reward, action scale, constraints: pre-training's task
sac_file: ../sac/finetune.yaml                # the paper's Table VI (Huber critic, -2 -> -7 entropy)
initial_agent: ../policy/pretrained_nominal_agent.ckpt   # networks + temperature, when the state folder has no checkpoint
state_dir: learner_state                      # replay file, ledger, checkpoint (`airhockey campaign run` sets it)
fsync: true                                   # fdatasync replay records and ledger lines
latency_window: 2000                          # actions in the latency median / p99 of the status
seed: 0
status_period_s: 1.0                          # the status at least this often [wall s]
