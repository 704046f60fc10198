#!/usr/bin/env bash
# The single-run variants behind scenarios/cartpole.toml's gamma and tau (docs/beyond.md, "Gymnasium
# environments"): each is run 0 of cartpole.toml with 4,000 episodes, the last 200 greedy, and prints the
# mean episode length per block of 475 learning episodes and over the exploit episodes.
#     bash reproduce/gym/cartpole_sweep.sh [DIR]      (DIR: where the histories go; default a temporary one)
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-$(mktemp -d)}
mkdir -p "$dir"
py=$here/.venv/bin/python
variant() {
    name=$1; shift
    "$here/.venv/bin/ncs-des" run "$here/scenarios/cartpole.toml" -o "$dir/$name.h5" --runs 1 --force --no-progress \
        --set run.trials=4000 --set run.exploit_trials=200 "$@" > /dev/null
    "$py" -c "
from ncs_des import analysis as an
s = an.trials('$dir/$name.h5', 'steps')[0]
print(f'{\"$name\":<28} learning {s[:3800].reshape(-1, 475).mean(1).round(1).tolist()}  exploit {s[3800:].mean():.1f}')"
}
zcs=(--set learner.gamma=0.71 --set learner.tau=0.1)
tax=(--set learner.tau=0.1)
variant zcs-gamma0.71-tau0.1 "${zcs[@]}"
variant gamma0.9-tau0.1 "${tax[@]}" --set learner.gamma=0.9
variant gamma0.95-tau0.1 "${tax[@]}"
variant gamma0.99-tau0.1 "${tax[@]}" --set learner.gamma=0.99
variant tau0.1-ga_rate0.05 "${tax[@]}" --set learner.ga_rate=0.05
variant tau0.1-beta0.2 "${tax[@]}" --set learner.beta=0.2
variant tau0.1-hidden8 "${tax[@]}" --set learner.hidden=8 --set learner.hidden_max=8
variant tau0.1-threshold0 "${tax[@]}" --set params.extra_node.threshold=0.0
variant tau0.1-population2000 "${tax[@]}" --set learner.population=2000
variant shipped-gamma0.95-tau0
variant tau0-ga_rate0.05 --set learner.ga_rate=0.05
variant tau0-gamma0.99 --set learner.gamma=0.99
variant tau0-seed2 --set run.seed=2
