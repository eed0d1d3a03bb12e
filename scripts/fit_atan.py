#!/usr/bin/env python3
"""Coefficients of rtw::Atan2 (src/se3.h): atan(t) = t + t x sum_k c_k x^k,
x = t^2, |t| <= tan(pi/8), as the degree-10 Chebyshev interpolant of
(atan(sqrt x)/sqrt x - 1)/x on [0, tan(pi/8)^2], computed in 60-digit decimal
arithmetic (standard library only). Prints the coefficients and the largest
relative error of atan with them rounded to double."""
import math
from decimal import Decimal, getcontext

getcontext().prec = 60
DEGREE = 10
B = Decimal(3) - 2 * Decimal(2).sqrt()  # tan(pi/8)^2


def h(x):
    """(atan(sqrt x)/sqrt x - 1)/x = sum_{k>=1} (-1)^k x^(k-1) / (2k + 1)."""
    total, term, k = Decimal(0), Decimal(1), 1
    while True:
        c = (-1) ** k * term / (2 * k + 1)
        total += c
        if abs(c) < Decimal(10) ** -55:
            return total
        term *= x
        k += 1


def solve(a, y):
    """Gauss-Jordan elimination with partial pivoting."""
    n = len(y)
    m = [row[:] + [y[i]] for i, row in enumerate(a)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        for r in range(n):
            if r != c:
                f = m[r][c] / m[c][c]
                m[r] = [u - f * v for u, v in zip(m[r], m[c])]
    return [m[i][n] / m[i][i] for i in range(n)]


def main():
    nodes = [B / 2 + B / 2 * Decimal(math.cos(math.pi * (k + 0.5) / (DEGREE + 1)))
             for k in range(DEGREE + 1)]
    coeffs = solve([[x ** j for j in range(DEGREE + 1)] for x in nodes], [h(x) for x in nodes])
    doubles = [float(c) for c in coeffs]
    worst = Decimal(0)
    for k in range(1, 2001):
        t = B.sqrt() * k / 2000
        x = t * t
        p = Decimal(0)
        for c in reversed(doubles):
            p = p * x + Decimal(c)
        exact = t + t * x * h(x)
        worst = max(worst, abs(t + t * x * p - exact) / exact)
    print(", ".join(repr(c) for c in doubles))
    print(f"max relative error of atan on [0, tan(pi/8)]: {float(worst):.3g}")


if __name__ == "__main__":
    main()
