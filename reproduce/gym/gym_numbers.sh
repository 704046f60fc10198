#!/usr/bin/env bash
# Write reproduce/gym/gym-numbers.txt (docs/beyond.md, "Gymnasium environments") from the histories its commands
# make, all in folder $1 under the names used there:
#   frozenlake.h5 frozenlake8x8.h5 cartpole.h5 fl-071.h5 fl-03.h5 fl8-g09.h5 fl8-g09-long.h5
#   fl8-constructivism.h5 fl8-constructivism-20000.h5 cartpole-20000.h5
# Usage: bash reproduce/gym/gym_numbers.sh DIR   (from the checkout)
set -euo pipefail
d=$1
py=.venv/bin/python
{
  echo "# the shipped scenarios (10, 10 and 5 runs)"
  $py reproduce/gym/gym_numbers.py frozenlake="$d/frozenlake.h5" frozenlake8x8="$d/frozenlake8x8.h5" cartpole="$d/cartpole.h5"
  $py reproduce/gym/gym_numbers.py random=CartPole-v1
  echo "# FrozenLake 4x4: gamma 0.71 (shipped) against the paper's 0.3, 2 runs each"
  $py reproduce/gym/gym_numbers.py gamma-0.71-2runs="$d/fl-071.h5" gamma-0.3-2runs="$d/fl-03.h5"
  echo "# FrozenLake 8x8: gamma 0.9, 10,000 and 20,000 trials (the last 1,000 exploit), 2 runs each"
  $py reproduce/gym/gym_numbers.py gamma-0.9="$d/fl8-g09.h5" gamma-0.9-20000-trials="$d/fl8-g09-long.h5"
  echo "# FrozenLake 8x8: self-adaptive constructivism (1 to 4 hidden nodes), 10,000 and 20,000 trials, 2 runs each"
  $py reproduce/gym/gym_numbers.py constructivism="$d/fl8-constructivism.h5" constructivism-20000-trials="$d/fl8-constructivism-20000.h5"
  echo "# CartPole: one run of 20,000 episodes (the last 500 exploit)"
  $py reproduce/gym/gym_numbers.py cartpole-20000="$d/cartpole-20000.h5"
} > reproduce/gym/gym-numbers.txt
