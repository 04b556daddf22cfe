"""The paper's published numbers, in one place: its grids, its protocol and its counts.

The paper is V. Heidrich-Meisner and C. Igel, "Evolution Strategies for Direct Policy
Search", Parallel Problem Solving from Nature (PPSN X), 2008. ``orl doublepole`` runs
its experiments and sets its counts beside ours; ``orl paper`` also tests its section 4
statements on our counts. Where each number is printed:

- section 3, "Experimental setup", and the columns of Table 1: the grids of sigma0,
  theta_max, alpha and sigma_NAC, CMA-ES's lambda = 6 and mu = 3, and the budget of
  10000 episodes a trial;
- Table 1: the successes out of 500 trials of CMA-ES per sigma0 and of random weight
  guessing per theta_max. The CMA-ES row is damaged in the published table: sigma0 = 1
  reads about 224, and the counts of sigma0 = 5 and 25 cannot be read (docs/paper.md);
- section 4, "Results": eNAC solved only (alpha, sigma_NAC) = (0.001, 100) and
  (0.01, 50), in 1 and 2 of 500 trials; its tests are chi-square tests at p < .05;
- Fig. 1d, its caption: eNAC at alpha = 0.01 and sigma_NAC = 1, started uniformly
  within r = 0.1 of the global optimum theta*.

theta* itself (Fig. 1 and Fig. 2 captions) is ``orlcli.envs.doublepole.THETA_STAR``,
beside the model it balances.
"""

from __future__ import annotations

#: Section 3 and Table 1's columns: the initial step sizes of CMA-ES, the box half-widths
#: of random search, and the step sizes and initial exploration of eNAC.
PAPER_SIGMA0 = (0.001, 0.01, 0.1, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 50.0)
PAPER_THETA_MAX = (0.001, 0.01, 0.1, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 50.0)
PAPER_ALPHA = (0.0001, 0.001, 0.01, 0.1, 0.3)
PAPER_NAC_SIGMA = (0.1, 1.0, 5.0, 10.0, 15.0, 25.0, 50.0, 100.0)
#: Section 3: CMA-ES's population size lambda (mu = lambda / 2 = 3 parents).
CMA_POPSIZE = 6
#: Section 3 and Table 1: trials per setting, and episodes per trial.
PAPER_TRIALS = 500
PAPER_BUDGET = 10_000
#: Table 1's success counts out of 500; sigma0 = 5 and 25 are illegible, so absent.
PAPER_CMA = {0.001: 151, 0.01: 172, 0.1: 201, 1.0: 224, 10.0: 144, 15.0: 145, 20.0: 141, 50.0: 161}
PAPER_RANDOM = {
    0.001: 0,
    0.01: 0,
    0.1: 0,
    1.0: 0,
    5.0: 171,
    10.0: 182,
    15.0: 191,
    20.0: 159,
    25.0: 113,
    30.0: 85,
    35.0: 77,
    50.0: 20,
}
#: Section 4: the only eNAC settings (alpha, sigma_NAC) that solved, and in how many of 500
#: trials; every other setting of the grid solved none.
PAPER_NAC_SUCCESSES = {(0.001, 100.0): 1, (0.01, 50.0): 2}
#: Section 4: the significance level of the paper's tests.
LEVEL = 0.05
#: Fig. 1d: eNAC from within ``FIG1D_RADIUS`` of theta*, at this alpha and sigma_NAC.
FIG1D_ALPHA = 0.01
FIG1D_SIGMA = 1.0
FIG1D_RADIUS = 0.1


def paper_successes(optimizer: str, value: float, nac_sigma: float | None) -> int | None:
    """The paper's success count out of 500 for a setting, or None where it gives none.

    ``optimizer`` is ``"cma"``, ``"random"`` or ``"nac"``; ``value`` is its swept parameter
    (sigma0, theta_max or alpha).
    """
    if optimizer == "cma":
        return PAPER_CMA.get(value)
    if optimizer == "random":
        return PAPER_RANDOM.get(value)
    if value in PAPER_ALPHA and nac_sigma in PAPER_NAC_SIGMA:
        return PAPER_NAC_SUCCESSES.get((value, nac_sigma), 0)
    return None
