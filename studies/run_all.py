"""`make accuracy`: the correctness studies at scale into docs/accuracy.md: the thesis's chapter 4-6
cases, the counting rules on random domains nobody tuned for, chapter 7's experiments, and the
input contract under fuzzing."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "benchmarks"))

import counting  # noqa: E402
import evidence_fast  # noqa: E402
import frontier_baselines  # noqa: E402
import fuzz_campaign  # noqa: E402
import laser_accuracy  # noqa: E402
import reproduce_ch7  # noqa: E402
import reproduce_thesis  # noqa: E402
import rips_constructions  # noqa: E402
from page import ROOT, write_page  # noqa: E402


def _what(module) -> str:
    return " ".join(module.__doc__.split("\n\n")[0].split())


def _fuzz(argv):
    def run():
        return fuzz_campaign.section(fuzz_campaign.campaign(argv), argv)
    return run


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fuzz-limit", type=int, default=None, help="at most this many scenario mutations")
    ap.add_argument("--section", default=None, metavar="HEADING",
                    help="run this section alone and put it in place in docs/accuracy.md")
    args = ap.parse_args(argv)
    fuzz_argv = [] if args.fuzz_limit is None else ["--limit", str(args.fuzz_limit)]
    sections = [("Chapters 4-6: the thesis's cases", "python studies/reproduce_thesis.py", reproduce_thesis,
                 lambda: reproduce_thesis.main()),
                ("Counting rules on random domains", "python studies/counting.py", counting, lambda: counting.main([])),
                ("Chapter 4's point-cloud constructions", "python studies/rips_constructions.py", rips_constructions,
                 lambda: rips_constructions.main([])),
                ("The fast evidence path against the exact one", "python studies/evidence_fast.py", evidence_fast,
                 lambda: evidence_fast.main([])),
                ("Laser-log maps against an independent grid", "python studies/laser_accuracy.py", laser_accuracy,
                 lambda: laser_accuracy.main([])),
                ("Chapter 7: exploration", "python studies/reproduce_ch7.py", reproduce_ch7,
                 lambda: reproduce_ch7.main([])),
                ("Chapter 7: strong frontier baselines", "python studies/frontier_baselines.py", frontier_baselines,
                 lambda: frontier_baselines.main([])),
                ("The input contract under fuzzing", "python studies/fuzz_campaign.py " + " ".join(fuzz_argv),
                 fuzz_campaign, _fuzz(fuzz_argv))]
    write_page(ROOT / "docs" / "accuracy.md", title="Accuracy", command="make accuracy" + (
                   f" (python studies/run_all.py {' '.join(argv)})" if argv else ""),
               intro="How right swarmmap is, today: each study's counts against the truth of the domains it "
                     "draws (random domains and seeds kept apart from those the rules were tuned on, beside the "
                     "thesis's own cases), and the input contract over every mutation. How fast it is: "
                     "[performance.md](performance.md).",
               sections=[(h, cmd.strip(), _what(mod), run) for h, cmd, mod, run in sections], only=args.section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
