"""
Generators by force strength
============================

How many points (generators) the beta_0 and beta_1 diagrams hold in each birth range: strong
(B > 2.5 mean normal forces), medium (1-2.5) and weak (< 1), against the pull force (SPEC
section 6).

    python examples/generators_by_strength.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _by_range import figure  # noqa: E402
from _gallery import parser  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    return figure(args, "count", "generators of beta_{k} (count)", "generators_by_strength",
                  "generators by birth range; dotted: first motion, dashed: escape")


if __name__ == "__main__":
    main()
