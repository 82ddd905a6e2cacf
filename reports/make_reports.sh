#!/usr/bin/env bash
# Regenerate this folder's figures, tables and export (with the unfinished runs' newest checkpoints)
# from the store (results.sqlite).
# Usage, from the repository root:  bash reports/make_reports.sh [OUT]   (OUT defaults to reports)
# `cgx report all` is not used: curves.* and schedule.* are session 6's (reports/README, Files).
set -euo pipefail
out="${1:-reports}"
capped=(--variant exploration-led-capped --task box_push)
# The chair sweep's setting from session 14: the multi-critic methods without the failure bootstrap,
# PPO and PPO+WS from chair-sharp-contact (a scalar critic has no head to bootstrap: the same runs).
chair=(--variant chair-sharp-no-failure-bootstrap --variant ppo=chair-sharp-contact
       --variant ppo+ws=chair-sharp-contact --task chair_transport)
chair_contact=(--variant chair-sharp-contact --task chair_transport)   # sessions 10-13's setting
chair_long=(--variant chair-sharp-no-failure-bootstrap-long --task chair_transport)   # 2400 updates (session 15-)
cgx report fig5 --out "$out"
cgx report table --out "$out"
cgx report stats --out "$out"
cgx report runs --out "$out"
cgx report fig5 "${capped[@]}" --out "$out/capped"
cgx report stats "${capped[@]}" --out "$out/capped"
cgx report runs "${capped[@]}" --out "$out/capped"
cgx report fig5 "${capped[@]}" --stochastic --out "$out/capped-sampled"
cgx report table "${capped[@]}" --stochastic --out "$out/capped-sampled"
cgx report fig5 "${chair[@]}" --out "$out/chair"
cgx report table "${chair[@]}" --out "$out/chair"
cgx report runs "${chair[@]}" --out "$out/chair"
cgx report stats "${chair[@]}" --out "$out/chair"
cgx report fig5 "${chair_contact[@]}" --out "$out/chair-contact"
cgx report table "${chair_contact[@]}" --out "$out/chair-contact"
cgx report runs "${chair_contact[@]}" --out "$out/chair-contact"
cgx report stats "${chair_contact[@]}" --out "$out/chair-contact"
cgx report fig5 "${chair_long[@]}" --out "$out/chair-long"
cgx report table "${chair_long[@]}" --out "$out/chair-long"
cgx report runs "${chair_long[@]}" --out "$out/chair-long"
cgx db export --csv "$out/export" --for-reports --carry --gzip metrics   # --carry: unfinished runs resume on the next machine
