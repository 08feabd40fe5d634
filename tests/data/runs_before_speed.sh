# Written at commit c9e2bc6 (before the colony speed work), from the repository root:
#   UAV_ACO_THREADS=2 bash tests/data/runs_before_speed.sh
set -e
D=${D:-tests/data/runs_before_speed}
mkdir -p $D
P="${PY:-.venv/bin/python} -m app.cli.main"
run() { name=$1; shift; $P plan "$@" --save-run $D/$name.json > /dev/null; echo "$name ok"; }
# the field's colonies (not in runs_before_one_world, which predates them), 2D and 3D
run acs_classic classic_matlab_aco_20x20_G -a acs --seed 3 --iterations 30
run mmas_classic classic_matlab_aco_20x20_G -a mmas --seed 4 --iterations 30
run acs_ls_project project_30x30_blocks -a acs_ls --seed 5 --iterations 20 --rule no-corner-cut
run acs_city32 city_32x32x8 -a acs --seed 6 --iterations 10
run mmas_city32 city_32x32x8 -a mmas --seed 7 --iterations 10 --stuck backtrack
# the two walk kernels with alpha != 1 (tau**alpha), and the threaded update on a map large enough to go parallel
run baca_classic_alpha classic_matlab_aco_20x20_G -a baca --seed 8 --iterations 30 --alpha 1.5
run iaca_city32_alpha city_32x32x8 -a iaca --seed 9 --iterations 12 --alpha 2 --rule no-corner-cut
run baca_city64 city_64x64x16 -a baca --seed 10 --iterations 8
run iaca_terrain64 terrain_64x64x16 -a iaca --seed 11 --iterations 8
