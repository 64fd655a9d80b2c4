"""Check the chute translation in docs/migration.md: run both sides and compare.

    /usr/bin/python3 docs/figures/migration_check.py CHUTE WORKDIR

CHUTE is the built examples/c/chute. The page's LAMMPS input is taken from the page
itself, written to WORKDIR/in.chute and run by `lmp` on the data file that CHUTE writes;
the page's C code must appear verbatim in examples/c/chute.c; and the comparison table
printed here must be the one in the page. Fails (exit 1) on any difference, or if the two
codes differ by more than 1e-10 (relative) in a thermo value up to step 10000.
"""
import os
import subprocess
import sys

PAGE = "docs/migration.md"
SOURCE = "examples/c/chute.c"
AGREE_UNTIL = 10000   # steps over which the two runs must agree to round-off
TOLERANCE = 1e-10     # relative; measured at most 6e-12 (c_1, step 9000)
TABLE_EVERY = 2000


def code_blocks(path):
    """The fenced code blocks of a Markdown file, each as a list of lines."""
    blocks, current = [], None
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("```"):
                if current is None:
                    current = []
                else:
                    blocks.append(current)
                    current = None
            elif current is not None:
                current.append(line)
    return blocks


def only(blocks, test, what):
    found = [b for b in blocks if b and test(b)]
    if len(found) != 1:
        sys.exit("%s: expected one code block with %s, found %d" % (PAGE, what, len(found)))
    return found[0]


def thermo_rows(lines):
    """{step: (atoms, ke, c_1)} from thermo lines 'step atoms ke c_1'."""
    rows = {}
    for line in lines:
        fields = line.split()
        if len(fields) == 4 and fields[0].isdigit():
            rows[int(fields[0])] = (int(fields[1]), float(fields[2]), float(fields[3]))
    return rows


def relative(a, b):
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: migration_check.py CHUTE WORKDIR")
    chute, work = os.path.abspath(sys.argv[1]), sys.argv[2]
    os.makedirs(work, exist_ok=True)
    blocks = code_blocks(PAGE)
    lammps_input = only(blocks, lambda b: any(l.startswith("read_data") for l in b),
                        "the LAMMPS input (read_data)")
    c_code = only(blocks, lambda b: b[0].startswith("int main("), "the C program")
    table = only(blocks, lambda b: b[0].split()[:2] == ["step", "KinEng"],
                 "the comparison table")
    with open(SOURCE) as f:
        if "\n".join(c_code) + "\n" not in f.read():
            sys.exit("%s: the C code in the page is not verbatim in %s" % (PAGE, SOURCE))
    with open(os.path.join(work, "in.chute"), "w") as f:
        f.write("\n".join(lammps_input) + "\n")

    ours = subprocess.run([chute, "data.chute"], cwd=work, check=True, capture_output=True,
                          text=True).stdout
    subprocess.run(["lmp", "-in", "in.chute", "-log", "log.lammps", "-screen", "none"],
                   cwd=work, check=True)
    with open(os.path.join(work, "log.lammps")) as f:
        theirs = thermo_rows(f)
    ours = thermo_rows(ours.splitlines())
    if sorted(ours) != sorted(theirs) or not ours:
        sys.exit("the thermo steps differ: libgran %s, LAMMPS %s" % (sorted(ours), sorted(theirs)))

    lines = ["%-6s %-18s %-18s %-10s %s" % ("step", "KinEng", "c_1", "d KinEng", "d c_1")]
    failed = []
    for step in sorted(ours):
        (n1, ke1, rot1), (n2, ke2, rot2) = ours[step], theirs[step]
        dke, drot = relative(ke1, ke2), relative(rot1, rot2)
        if n1 != n2 or (step <= AGREE_UNTIL and max(dke, drot) > TOLERANCE):
            failed.append(step)
        if step % TABLE_EVERY == 0:
            lines.append("%-6d %-18.12g %-18.12g %-10.1e %.1e" % (step, ke1, rot1, dke, drot))
    print("\n".join(lines))
    if failed:
        sys.exit("libgran and LAMMPS differ beyond %g at steps %s" % (TOLERANCE, failed))
    if lines != table:
        sys.exit("%s: the comparison table differs from the one above" % PAGE)
    print("the page's LAMMPS input and C program agree to %g up to step %d; table as in %s"
          % (TOLERANCE, AGREE_UNTIL, PAGE))


if __name__ == "__main__":
    main()
