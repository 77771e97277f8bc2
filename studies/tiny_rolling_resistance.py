#!/usr/bin/env python3
"""Loose vs dense on the regression test's tiny columns, collapsed with a rolling spring.

usage: /usr/bin/python3 studies/tiny_rolling_resistance.py SHOAL OUT_DIR MU_R [MU_R ...]

Command (the rolling-resistance table of docs/validation.md, "Full geometry"; no figure; ~15 s a run):
    /usr/bin/python3 studies/tiny_rolling_resistance.py build/shoal results/tiny_rr 0 0.1 0.3

Prepares the tiny dense and loose columns of the regression tests (shoal_post.tiny_columns:
PREPARE, PROTOCOLS; seeds 5-8, reused from OUT_DIR if already there) and collapses each with
their COLLAPSE scene plus `contact.rolling_friction = MU_R`, `rolling_model = "spring"`
(MU_R = 0: the shipped collapse, no rolling resistance), one thread each. Prints one line per
run: packing, seed, mu_r, L_f/L_i, H_f/H_i, stopped_by, t_stop, then the mean L_f/L_i per
packing and mu_r.
"""
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import shoal_post.tiny_columns as tc  # noqa: E402  (the scene templates)
from shoal_post.results import PACKING, read_summary  # noqa: E402

SEEDS = (5, 6, 7, 8)


def main():
    if len(sys.argv) < 4:
        sys.stderr.write(__doc__)
        return 2
    shoal, out = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    mus = [float(v) for v in sys.argv[3:]]
    os.makedirs(out, exist_ok=True)

    def run(args):
        p = subprocess.run([shoal] + args, cwd=out, capture_output=True, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
        if p.returncode:
            sys.exit("tiny_rolling_resistance: %s failed (%d)\n%s%s" % (args, p.returncode, p.stdout, p.stderr))

    means = {}
    for seed in SEEDS:
        for kind, proto in tc.PROTOCOLS.items():
            tag = "%s_seed%d" % (kind, seed)
            prep = os.path.join(out, "prepare_" + tag)
            if not os.path.exists(os.path.join(prep, PACKING)):
                scene = os.path.join(out, "prepare_%s.toml" % tag)
                with open(scene, "w") as f:
                    f.write(tc.PREPARE.format(kind=kind, **dict(proto, seed=seed)))
                run(["run", scene, "--out", prep, "-q"])
            for mu in mus:
                text = tc.COLLAPSE.format(kind=kind, packing=os.path.join(prep, PACKING), t_end=tc.T_END)
                if mu > 0:
                    if "friction = 0.5\n" not in text:
                        sys.exit("tiny_rolling_resistance: the COLLAPSE scene changed (no 'friction = 0.5')")
                    text = text.replace("friction = 0.5\n", 'friction = 0.5\nrolling_friction = %g\nrolling_model = "spring"\n' % mu, 1)
                name = "collapse_%s_mur%g" % (tag, mu)
                with open(os.path.join(out, name + ".toml"), "w") as f:
                    f.write(text)
                run(["run", os.path.join(out, name + ".toml"), "--out", os.path.join(out, name), "-q"])
                s = read_summary(os.path.join(out, name))
                means.setdefault((kind, mu), []).append(s["runout_Lf_over_Li"])
                print(kind, seed, mu, "%.2f" % s["runout_Lf_over_Li"], "%.3f" % s["height_Hf_over_Hi"],
                      s["stopped_by"], "%.3f" % s["t_stop_s"], flush=True)
    for (kind, mu), v in sorted(means.items()):
        print("mean L_f/L_i %s mu_r = %g: %.3f over seeds %s" % (kind, mu, sum(v) / len(v), SEEDS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
