#!/usr/bin/env python3
"""pour.py: pour a few thousand grains onto a frozen rough bed and let them settle.

The same system as examples/c/pour.c (same RNG, particle order, parameters and steps),
printing the same progress table. Reduced units: grain diameter about 1, density 1,
gravity 1.

    python3 examples/python/pour.py [final_state.txt]

With a path, the final state is written there: one line per particle in id order,
"%.17g" for x y z vx vy vz, for bitwise comparison with the C version.
"""

import math
import os
import sys
import time

# find the binding in the source tree when it is not installed
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "bindings", "python"))
import gran  # noqa: E402

MASK = (1 << 64) - 1


class SplitMix64:
    """splitmix64: a tiny deterministic generator, so every run gives the same numbers."""

    def __init__(self, seed: int) -> None:
        self.state = seed & MASK

    def uniform(self, lo: float, hi: float) -> float:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        return lo + (hi - lo) * float(z >> 11) / 9007199254740992.0  # [0, 1) * 2^53


BED, SIDE, LAYERS, ROWS = 30, 24, 5, 20
NBED, NGRAIN = BED * BED, SIDE * SIDE * LAYERS   # 900 frozen bed spheres, 2880 grains
NTOTAL = NBED + NGRAIN


def main() -> int:
    # contact law (LAMMPS: pair_style gran/hooke/history 2000 NULL 50 NULL 0.5 1)
    kn, gamma_n, xmu, dampflag = 2000.0, 50.0, 0.5, 1
    dt, t_end, skin = 5e-4, 16.0, 0.1
    L = 30.0                       # box side in x and y, periodic
    spacing = L / SIDE             # 1.25: a loose lattice
    z0 = 1.5                       # height of the lowest lattice layer
    lo, hi = [0.0, 0.0, -1.0], [L, L, z0 + LAYERS * spacing + 1.0]

    meff = 0.5 * (4.0 / 3.0 * math.pi * 0.45 * 0.45 * 0.45)
    t_c = math.pi / math.sqrt(kn / meff - 0.25 * gamma_n * gamma_n)
    chunk = int(t_end / dt + 0.5) // ROWS

    rng = SplitMix64(2024)
    x, v, radius = [], [], []
    for i in range(BED):           # the bed: a jittered square lattice around z = 0
        for j in range(BED):
            x.append((i + 0.5) * (L / BED) + rng.uniform(-0.1, 0.1))
            x.append((j + 0.5) * (L / BED) + rng.uniform(-0.1, 0.1))
            x.append(rng.uniform(-0.15, 0.15))
            v += [0.0, 0.0, 0.0]
            radius.append(0.5)
    for k in range(LAYERS):        # the grains: radius 0.45-0.55, small velocities
        for i in range(SIDE):
            for j in range(SIDE):
                x += [(i + 0.5) * spacing, (j + 0.5) * spacing, z0 + k * spacing]
                v += [rng.uniform(-0.1, 0.1) for _ in range(3)]
                radius.append(rng.uniform(0.45, 0.55))

    with gran.System() as s:
        s.set_box(lo, hi, [True, True, False])
        s.set_timestep(dt)
        s.set_skin(skin)
        s.set_gravity([0.0, 0.0, -1.0])
        s.set_pair_style(gran.Model.HOOKE_HISTORY, kn, gamma_n, xmu, dampflag)
        ids = s.add_particles(x, radius, 1.0, v=v)
        for b in range(NBED):
            s.set_frozen(int(ids[b]), True)

        print("libgran %s, %s: %d grains poured onto %d frozen bed spheres"
              % (gran.library_version(), gran.model_name(gran.Model.HOOKE_HISTORY), NGRAIN, NBED))
        print("dt = %g = t_c/%.0f (shortest contact time t_c = %.3g), %d steps"
              % (dt, t_c / dt, t_c, ROWS * chunk))
        print("particle-steps/s counts all %d particles, frozen ones included\n" % NTOTAL)
        print("%8s %8s %15s %9s %17s %6s" % ("step", "time", "kinetic energy", "contacts",
                                             "particle-steps/s", "done"))
        # one call for the whole run; the progress callback prints a thermo row every chunk
        thermo = {"ke": 0.0, "peak": 0.0}

        def row(p):
            thermo["ke"] = p.kinetic
            thermo["peak"] = max(thermo["peak"], p.kinetic)
            print("%8d %8.2f %15.6g %9d %17.3g %5.1f%%" % (
                p.step, p.time, p.kinetic, p.contacts, p.particle_steps_per_second,
                100.0 * p.call_step / p.call_steps), flush=True)

        s.set_progress_callback(row, chunk)
        start = time.perf_counter()
        s.step(ROWS * chunk)
        busy = time.perf_counter() - start
        ke, ke_peak = thermo["ke"], thermo["peak"]

        pos, vel = list(s.positions), list(s.velocities)   # flat or rows, both work below
        flat = lambda a: [c for row in a for c in row] if a and hasattr(a[0], "__len__") else a
        pos, vel = flat(pos), flat(vel)
        ztop = max(pos[3 * g + 2] + radius[g] for g in range(NBED, NTOTAL))
        print("\nsettled: kinetic energy %.3g (%.1e of its peak), %d contacts, pile height "
              "%.2f, %.3g particle-steps/s"
              % (ke, ke / ke_peak, s.contact_count, ztop, NTOTAL * (ROWS * chunk) / busy))

        if len(sys.argv) > 1:
            with open(sys.argv[1], "w") as f:
                for p in range(NTOTAL):
                    f.write(" ".join("%.17g" % float(c)
                                     for c in pos[3 * p:3 * p + 3] + vel[3 * p:3 * p + 3]) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
