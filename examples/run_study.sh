#!/bin/bash
# The full-scale study's campaigns (docs/paper-reproduction.md), one after another, each resumable:
# run this again to continue where it stopped. Start it in the background of a fixed commit's
# worktree, so that work on the main tree cannot change the code its engines run:
#   git worktree add ~/sinkdem-study/wt-$(git rev-parse --short HEAD) HEAD   (and make setup there)
#   WT=~/sinkdem-study/wt-XXXX setsid nohup examples/run_study.sh >/dev/null 2>&1 &
# WT: the worktree the campaigns run from (default: this checkout); CAMPAIGNS: which, in order;
# NP: MPI ranks per run (1 while tests share a 2-core machine, 2 when it is idle);
# STUDY: where the campaign folders and logs go; SINKDEM_CACHE: the bed cache (both outside the tree).
# It waits until no other `sinkdem campaign examples/...` runs on the machine (WAIT_FOR: that
# pattern; two campaigns of two ranks each on two cores would oversubscribe them), for nothing else.
# chain.log in STUDY gets each campaign's start and its exit status.
set -u
WT=${WT:-$(cd "$(dirname "$0")/.." && pwd)}
NP=${NP:-2}
STUDY=${STUDY:-$HOME/sinkdem-study}
export SINKDEM_CACHE=${SINKDEM_CACHE:-$HOME/sinkdem-cache}
mkdir -p "$STUDY"
L=$STUDY/chain.log
cd "$WT" || exit 1
WAIT_FOR=${WAIT_FOR:-sinkdem campaign examples/}  # the command line of a campaign to wait for
while pgrep -f "$WAIT_FOR" >/dev/null; do sleep 20; done
for c in ${CAMPAIGNS:-paper_full_liggghts_nodamp paper_full_liggghts paper_full_gaps paper_full}; do
  out=$STUDY/${c//_/-}
  echo "=== $(date -u +%FT%TZ) $c -> $out (np $NP, $(git -C "$WT" rev-parse --short HEAD))" >> "$L"
  .venv/bin/sinkdem campaign "examples/$c.toml" -o "$out" --jobs 1 --np "$NP" >> "$STUDY/${c//_/-}.log" 2>&1
  rc=$?  # before the date's command substitution, which sets $? again
  echo "=== $(date -u +%FT%TZ) $c exit $rc" >> "$L"
done
