#!/usr/bin/env bash
# Run CI (.ci/run) several times in a row on a clean clone of main while another process keeps
# one core busy: the suite must hold on a loaded host. Usage (from the repository root):
#   scripts/ci_under_load.sh CLONE_DIR [RUNS]
# CLONE_DIR: a clone beside ../shared (so the real ROS 2 tools are found), made if missing;
# its .venv and .venv-launch-testing are kept between runs. Results: CLONE_DIR/ci_under_load.txt
set -u
clone=$1
runs=${2:-3}
main=$(pwd)
[ -d "$clone/.git" ] || git clone -q "$main" "$clone"
cd "$clone" || exit 2
git fetch -q "$main" main && git reset -q --hard FETCH_HEAD
sh -c 'while :; do :; done' &
hog=$!
trap 'kill $hog 2>/dev/null' EXIT
echo "series at $(git log --oneline -1)" >> ci_under_load.txt
failed=0
for run in $(seq 1 "$runs"); do
  git clean -qfdx -e .venv -e .venv-launch-testing -e 'ci_under_load*'
  start=$(date +%s)
  CI=true .ci/run < /dev/null > "ci_under_load_$run.log" 2>&1
  rc=$?
  [ $rc -eq 0 ] || failed=1
  echo "run $run: rc=$rc $(( $(date +%s) - start )) s; $(tail -1 "ci_under_load_$run.log")" \
    >> ci_under_load.txt
done
exit $failed
