"""
Total persistence by force strength
===================================

The total persistence ``TP = sum (B - D)`` of the beta_0 and beta_1 diagrams (SPEC section 6),
split by the birth of each point: strong (B > 2.5 mean normal forces), medium (1-2.5) and weak
(< 1), against the pull force. Log scale: the ranges differ by decades.

    python examples/persistence_by_strength.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _by_range import figure  # noqa: E402
from _gallery import parser  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    return figure(args, "TP", "total persistence of beta_{k} (units of F_n,a)", "persistence_by_strength",
                  "total persistence by birth range; dotted: first motion, dashed: escape")


if __name__ == "__main__":
    main()
