#!/bin/bash
# The CalculiX 2.20 peer check of the plain ring on the dca160 cam (docs/validation.md,
# "Geometrically nonlinear kinematics"): every run of the table, one ccx at a time, in a work
# directory (default /tmp/ccx_ring), then the table. Needs `ccx` (apt-get install calculix-ccx);
# about 35 min on one core.
set -e
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
P=${PYTHON:-$root/.venv/bin/python}
work=${1:-/tmp/ccx_ring}
mkdir -p "$work" && cd "$work"
export OMP_NUM_THREADS=1 CCX_NPROC_EQUATION_SOLVER=1
run() { name=$1; shift; $P "$here/gen.py" "$name" --quarter "$@" >/dev/null
        ( time ccx -i "$name" > "$name.log" 2>&1 ) 2> "$name.time"; }
# the cam alone (its own reactions, subtracted from the contact runs' cam reactions)
$P "$here/gen.py" q_cam_lin --quarter --camonly --inc0 1.0 --incmax 1.0 >/dev/null && ccx -i q_cam_lin > q_cam_lin.log 2>&1
$P "$here/gen.py" q_cam_nl --quarter --camonly --nlgeom --inc0 0.1 --incmax 0.2 >/dev/null && ccx -i q_cam_nl > q_cam_nl.log 2>&1
$P "$here/gen.py" q_cam8_nl --quarter --camonly --nlgeom --ncam 8000 >/dev/null && ccx -i q_cam8_nl > q_cam8_nl.log 2>&1
run q_lin --K 1e6 --sinf 1e-5 --inc0 1.0 --incmax 1.0
run q_nl4 --nlgeom --K 1e4 --sinf 1e-5 --inc0 0.1 --incmax 0.2
run q_nl5 --nlgeom --K 1e5 --sinf 1e-5 --inc0 0.1 --incmax 0.2
run q_nl6 --nlgeom --K 1e6 --sinf 1e-5
run q_nl7 --nlgeom --K 1e7 --sinf 1e-5
run q_nl6_c8 --nlgeom --K 1e6 --sinf 1e-5 --ncam 8000
cd "$work" && PYTHONPATH="$here" $P "$here/table.py"
