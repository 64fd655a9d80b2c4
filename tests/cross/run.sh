#!/bin/sh
# The same pour in C, Fortran and Python must end in bitwise-identical states: each
# example writes its final positions and velocities with 17 significant digits, and
# tests/cross/same_state.py compares the numbers exactly.
# Usage: tests/cross/run.sh C_EXAMPLE FORTRAN_EXAMPLE PYTHON [PYTHON...]
set -u
c_example=$1 f_example=$2
shift 2
out=build/tests/cross
mkdir -p "$out"
passed=0 failed=0
"$c_example" "$out/c.txt" > /dev/null || { echo "the C example failed"; exit 1; }
compare() { # name file
    if python3 tests/cross/same_state.py "$out/c.txt" "$2"; then
        echo "ok: $1 matches C bit for bit"; passed=$((passed + 1))
    else
        echo "FAIL: $1 differs from C"; failed=$((failed + 1))
    fi
}
if "$f_example" "$out/fortran.txt" > /dev/null; then compare Fortran "$out/fortran.txt"
else echo "FAIL: the Fortran example failed"; failed=$((failed + 1)); fi
for py in "$@"; do
    name=$(basename "$py")
    if "$py" examples/python/pour.py "$out/$name.txt" > /dev/null; then compare "Python ($py)" "$out/$name.txt"
    else echo "FAIL: the Python example failed under $py"; failed=$((failed + 1)); fi
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
