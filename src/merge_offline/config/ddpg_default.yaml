# DDPG training defaults (merge_offline.train_config.TrainConfig; unknown keys are rejected).
# The paper's implementation (Section VII and the authors' autonomous-learning-library settings).
# Override on the command line: python scripts/train.py --traffic medium --seed 1 --total_steps 90000
algorithm: ddpg          # ddpg | td3 | sac
traffic: heavy           # heavy | medium | low | moderate | fast (config/traffic_models.yaml)
total_steps: 1000000     # the authors: 1e6 frames (then 1e6 more at lr 2e-5)
seed: 0

discount: 0.98
learning_rate: 2.0e-4
lr_schedule: cosine      # cosine decay to 0 at total_steps
batch_size: 100
polyak_tau: 0.005
replay_size: 1000000
learning_starts: 5000    # warm-up transitions before the first gradient step
exploration_sigma: 0.5   # m/s^3 Gaussian noise on the jerk (scaled by 1/5 into SB3's [-1, 1] action space)
hidden_sizes: [400, 300] # ReLU, actor and critic
train_freq: 1
gradient_steps: 1

reward_success: 10.0     # w1: +w1 merge, -w1 crash (the paper's reward r = w1 s - w2 - w3 u^2)
reward_per_step: 0.02    # w2: every 0.2 s tick
reward_jerk: 0.02        # w3: times jerk^2

eval_every: 10000
eval_episodes: 30
final_eval_episodes: 200
eval_seed_base: 10000000
checkpoint_every: 25000
save_replay_buffer: false
output_dir: ""           # empty: runs/train/<traffic>-<algorithm>-s<seed>
torch_threads: 1
