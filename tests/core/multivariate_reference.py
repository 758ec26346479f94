#!/usr/bin/python3
"""Independent numpy reference of the learned multivariate residual (docs/multivariate.md).

Written from the equations (M1)-(M5) of the document, not from the C++: the calibration window is
buffered and its mean and covariance taken in two passes; the regression is solved with
numpy.linalg.solve; the principal components come from numpy.linalg.eigh; the SPE offset of the
first fit is the literal mean SPE over the buffered calibration samples (the C++ uses the closed
form, the sum of the discarded eigenvalues), and after an update the expected SPE
trace((I - P P') R) of the refitted model.

Input CSV (header line): learn,<channel>,... with learn 0 or 1 and one column per model channel,
values in SI ("nan" allowed). Output CSV (header line): fault,available,residual,estimate,nis, one
row per input row; fault is 1 for a non-finite input, numbers are printed with 17 digits.

Run by tests/core/multivariate_residual_test.cc under /usr/bin/python3 (Debian's, with numpy).
"""

import argparse
import math
import sys

import numpy as np

STD_FLOOR_RELATIVE = 1e-12
EIGENVALUE_FLOOR = 1e-12


class Model:
    """(M2)-(M4) fitted from a mean and a population covariance."""

    def __init__(self, args, names, mean, cov):
        self.method = args.method
        self.mean = mean.copy()
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        self.sd = np.maximum(sd, STD_FLOOR_RELATIVE * (np.abs(mean) + 1.0))
        self.corr = cov / np.outer(self.sd, self.sd)
        p = len(names)
        if self.method == "regression":
            t = names.index(args.target)
            others = [j for j in range(p) if j != t]
            a = self.corr[np.ix_(others, others)] + args.ridge * np.eye(p - 1)
            beta = np.linalg.solve(a, self.corr[others, t])
            self.t, self.others, self.beta = t, others, beta
        else:
            lam, vec = np.linalg.eigh(self.corr)
            order = np.argsort(lam)[::-1]
            lam, vec = lam[order], vec[:, order]
            share = np.cumsum(lam) / np.trace(self.corr)
            k = int(np.searchsorted(share >= args.variance_fraction, True)) + 1
            k = min(max(k, 1), p - 1)
            self.k, self.lam, self.p_mat = k, lam[:k], vec[:, :k]
            projector = np.eye(p) - self.p_mat @ self.p_mat.T
            self.offset = max(float(np.trace(projector @ self.corr)), 0.0)

    def spe_t2(self, x):
        z = (x - self.mean) / self.sd
        scores = self.p_mat.T @ z
        off = z - self.p_mat @ scores
        return float(off @ off), float(np.sum(scores**2 / np.maximum(self.lam, EIGENVALUE_FLOOR)))

    def evaluate(self, x):
        """(residual, estimate, nis) of one sample."""
        if self.method == "regression":
            z_others = (x[self.others] - self.mean[self.others]) / self.sd[self.others]
            prediction = self.mean[self.t] + self.sd[self.t] * float(self.beta @ z_others)
            return x[self.t] - prediction, prediction, math.nan
        spe, t2 = self.spe_t2(x)
        return spe - self.offset, spe, t2


def run(args, names, learn, data):
    rows = []
    calibration = []
    skipped = 0
    model = None
    mean = cov = None
    since_refit = 0
    f = args.update_forgetting_factor
    for flag, x in zip(learn, data):
        if not np.all(np.isfinite(x)):
            rows.append((1, 0, math.nan, math.nan, math.nan))
            continue
        if model is None:
            if skipped < args.calibration_skip_samples:
                skipped += 1
            else:
                calibration.append(x)
                if len(calibration) == args.calibration_samples:
                    window = np.array(calibration)
                    mean = window.mean(axis=0)
                    centred = window - mean
                    cov = centred.T @ centred / len(window)  # (M1), population
                    model = Model(args, names, mean, cov)
                    if model.method == "pca_spe":
                        # The offset of the first fit, literally: the mean SPE over the window.
                        model.offset = float(np.mean([model.spe_t2(c)[0] for c in calibration]))
            rows.append((0, 0, math.nan, math.nan, math.nan))
            continue
        residual, estimate, nis = model.evaluate(x)
        rows.append((0, 1, residual, estimate, nis))
        if f < 1.0 and flag:
            d = x - mean  # (M5), the mean before its update
            mean = mean + (1.0 - f) * d
            cov = f * cov + (1.0 - f) * np.outer(d, d)
            since_refit += 1
            if since_refit == args.refit_every:
                since_refit = 0
                model = Model(args, names, mean, cov)
    return rows


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--input", required=True)
    parser.add_argument("--output", required=True)
    parser.add_argument("--method", choices=["regression", "pca_spe"], required=True)
    parser.add_argument("--target", default="")
    parser.add_argument("--calibration_samples", type=int, required=True)
    parser.add_argument("--calibration_skip_samples", type=int, default=0)
    parser.add_argument("--ridge", type=float, default=0.0)
    parser.add_argument("--variance_fraction", type=float, default=0.99)
    parser.add_argument("--update_forgetting_factor", type=float, default=1.0)
    parser.add_argument("--refit_every", type=int, default=100)
    args = parser.parse_args(argv)
    with open(args.input) as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(args.input, delimiter=",", skiprows=1, ndmin=2)
    names = header[1:]
    rows = run(args, names, table[:, 0] != 0, table[:, 1:])
    with open(args.output, "w") as f:
        f.write("fault,available,residual,estimate,nis\n")
        for row in rows:
            f.write("%d,%d,%s,%s,%s\n" % (row[0], row[1], *("%.17g" % v for v in row[2:])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
