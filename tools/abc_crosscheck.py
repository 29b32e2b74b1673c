#!/usr/bin/env python3
"""pyabc's ABC-SMC on the toy model brids' own fit is checked against.

Toy model (docs/MODEL.md, "Fitting", "Cross-check"): a normal mean mu with a uniform
prior U(LOW, HIGH); the data are N = 10 draws of N(mu, 1), summarised by their mean, so a
simulation is mu + Z / sqrt(N); the distance is |m_sim - m_obs|. The schedule is brids':
generation 0 keeps every prior draw (initial epsilon infinite), then epsilon_t is the
weighted median of the previous population's distances; the kernel is a multivariate
normal with twice the population's weighted covariance (bandwidth factor 1, scaling 2).

Prints one JSON line: the posterior mean, standard deviation and effective sample size
of the last population, and the epsilon schedule. Used by
crates/brids-lab/tests/model_fit.rs (pyabc_agrees_on_the_toy_model).

    python3 tools/abc_crosscheck.py --observed 0.4 --low 0 --high 3 \
        --population 1000 --generations 6 --seed 1
"""

import argparse
import json
import os
import tempfile

import numpy as np
import pyabc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--observed", type=float, required=True)
    ap.add_argument("--low", type=float, required=True)
    ap.add_argument("--high", type=float, required=True)
    ap.add_argument("--n", type=int, default=10, help="draws the observed mean is of")
    ap.add_argument("--population", type=int, default=1000)
    ap.add_argument("--generations", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    np.random.seed(a.seed)

    def model(p):
        return {"m": p["mu"] + rng.standard_normal() / np.sqrt(a.n)}

    def distance(x, y):
        return abs(x["m"] - y["m"])

    prior = pyabc.Distribution(mu=pyabc.RV("uniform", a.low, a.high - a.low))
    abc = pyabc.ABCSMC(
        model,
        prior,
        distance,
        population_size=a.population,
        transitions=pyabc.MultivariateNormalTransition(
            scaling=2.0, bandwidth_selector=lambda n, d: 1.0
        ),
        eps=pyabc.QuantileEpsilon(initial_epsilon=1e300, alpha=0.5, weighted=True),
        sampler=pyabc.sampler.SingleCoreSampler(),
    )
    with tempfile.TemporaryDirectory() as d:
        abc.new("sqlite:///" + os.path.join(d, "abc.db"), {"m": a.observed})
        h = abc.run(max_nr_populations=a.generations)
        df, w = h.get_distribution(m=0, t=h.max_t)
        mu = df["mu"].to_numpy()
        w = w / w.sum()
        mean = float(np.sum(w * mu))
        sd = float(np.sqrt(np.sum(w * (mu - mean) ** 2)))
        ess = float(1.0 / np.sum(w**2))
        eps = [float(e) for e in h.get_all_populations()["epsilon"].to_numpy()[1:]]
    print(json.dumps({"mean": mean, "sd": sd, "ess": ess, "epsilon": eps}))


if __name__ == "__main__":
    main()
