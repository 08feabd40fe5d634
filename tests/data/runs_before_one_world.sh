set -e
D=tests/data/runs_before_one_world
U=.venv/bin/uav-aco
run() { name=$1; shift; $U plan "$@" --save-run $D/$name.json > /dev/null; echo "$name ok"; }
# 2D, every algorithm under every 2D rule (classic map)
for r in corner no-squeeze no-corner-cut 4; do
  rr=${r/no-/no_}; rr=${rr/-/_}
  run baca_classic_$rr classic_matlab_aco_20x20_G -a baca --rule $r --seed 3 --iterations 40 &
  run iaca_classic_$rr classic_matlab_aco_20x20_G -a iaca --rule $r --seed 4 --iterations 40 &
  run ga_classic_$rr classic_matlab_aco_20x20_G -a ga --rule $r --seed 5 --generations 40 &
  wait
done
run iaca_default classic_matlab_aco_20x20_G -a iaca &
run baca_default classic_matlab_aco_20x20_G -a baca &
wait
run ga_default classic_matlab_aco_20x20_G -a ga &
run optimal_classic classic_matlab_aco_20x20_G -a optimal &
wait
# variants of the colony's options
run iaca_backtrack_eta_goal project_30x30_blocks -a iaca --stuck backtrack --eta-mode goal --seed 7 --iterations 30 &
run iaca_fixed_q0_rho project_30x30_blocks -a iaca --q0-mode fixed --q0 0.3 --rho-mode fixed --rho0 0.4 --seed 8 --iterations 30 &
wait
run baca_step_heuristic winsleo_variant_20x20 -a baca --heuristic step --stuck backtrack --seed 9 --iterations 30 --ants 20 &
run iaca_maze movingai_maze-32-32-2 -a iaca --seed 2 --iterations 25 --alpha 2 --beta 5 &
wait
run ga_room_opts movingai_room-32-32-4 -a ga --seed 11 --generations 30 --population 30 --elite 3 --tournament 3 --waypoints 2 --bias 0.5 &
run iaca_random movingai_random-32-32-20 -a iaca --rule no-corner-cut --seed 12 --iterations 20 &
wait
# 3D, every algorithm under every 3D rule
for r in corner no-corner-cut 6; do
  rr=${r/no-/no_}; rr=${rr/-/_}
  run baca_city32_$rr city_32x32x8 -a baca --rule $r --seed 3 --iterations 15 &
  run iaca_city32_$rr city_32x32x8 -a iaca --rule $r --seed 4 --iterations 15 &
  wait
  run ga_city32_$rr city_32x32x8 -a ga --rule $r --seed 5 --generations 15 &
  run optimal_city32_$rr city_32x32x8 -a optimal --rule $r &
  wait
done
run iaca_terrain64_backtrack terrain_64x64x16 -a iaca --seed 6 --iterations 8 --stuck backtrack &
run iaca_city64 city_64x64x16 -a iaca --seed 1 --iterations 8 &
wait
