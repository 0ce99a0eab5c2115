#!/usr/bin/python3
"""The study's statements against the fits of a sweep table: residual ranges per I class and the
fitted constants with their errors, as Markdown (for docs/paper_comparison.md).

    tools/compare_study.py [docs/results/simple_shear_fit.json]

Residuals are data/model - 1 at the fitted points (rheodem fit), split at I = 0.1 as the study
states phi's agreement (+-2 % up to I ~ 0.1, +-3 % above).
"""
import argparse
import json

MODELS = ["phi_soft", "mu_soft", "C_published", "C_additive", "C_jamming", "C_jamming4"]


def residual_range(fit, select):
    r = [x for x, I in zip(fit["relative_residuals"], fit["I"]) if select(I)]
    return f"{100 * min(r):+.1f} … {100 * max(r):+.1f} % ({len(r)})" if r else "—"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("fit", nargs="?", default="docs/results/simple_shear_fit.json")
    args = ap.parse_args()
    with open(args.fit) as f:
        j = json.load(f)
    fits = [x for x in j["fits"] if x["model"] in MODELS]
    print("| variant | model | points | residuals I ≤ 0.1 (points) | residuals I > 0.1 (points) | largest relative error of a constant |")
    print("|---|---|---|---|---|---|")
    for x in fits:
        worst = max((abs(v["error"] / v["value"]) if v["value"] and v["error"] is not None else float("inf"), k)
                    for k, v in x["parameters"].items())
        print(f"| {x['variant']} | {x['model']} | {x['points']} | {residual_range(x, lambda I: I <= 0.1)} | "
              f"{residual_range(x, lambda I: I > 0.1)} | {100 * worst[0]:.0f} % ({worst[1]}) |")
    print("\n| variant | model | constants (± one standard error) |")
    print("|---|---|---|")
    for x in fits:
        consts = ", ".join(f"{k} = {v['value']:.4g} ± {v['error']:.2g}" for k, v in x["parameters"].items())
        print(f"| {x['variant']} | {x['model']} | {consts} |")


if __name__ == "__main__":
    main()
