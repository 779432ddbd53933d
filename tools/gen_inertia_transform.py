"""Generate the straight-line body of ``robot._compiled_dynamics._inertia_to_parent`` (run by hand; prints Python source).

The compiled ABA spends most of its time mapping a joint's articulated
inertia into its parent's frame, ``IA_parent += X^T Ia X`` with ``X`` the
motion transform ``liMi.actInv`` of the pose (R, p) of the joint's frame in
its parent's. Written with arrays and loops, numba reloads every operand
from memory (it cannot prove the arrays do not alias); written as one
straight-line block of scalars, everything stays in registers. This script
writes that block from the block formulas (A, C symmetric; P = [p]x)::

    A' = R A R^T, B' = R B R^T, C' = R C R^T, Q = P A', W = P B'
    X^T Ia X = [[A', B' + Q^T], [B'^T + Q, C' + W + W^T + P Q^T]]

with SymPy's common-subexpression elimination, and
tests/robot/test_compiled_dynamics.py checks the kernels that use it against
Pinocchio on every built-in robot. Packed symmetric storage: entry (r, c),
r <= c, of a 6 x 6 symmetric matrix is element ``SYM[r][c]`` of a (21,) row.

    python tools/gen_inertia_transform.py > /tmp/block.py
"""

import sympy as sp

SYM = [[0] * 6 for _ in range(6)]
_k = 0
for _r in range(6):
    for _c in range(_r, 6):
        SYM[_r][_c] = SYM[_c][_r] = _k
        _k += 1


def main() -> None:
    R = sp.Matrix(3, 3, sp.symbols("r0:9"))
    p = sp.Matrix(sp.symbols("p0:3"))
    m = sp.symbols("m0:21")
    Ia = sp.Matrix(6, 6, lambda r, c: m[SYM[r][c]])
    A, B, C = Ia[:3, :3], Ia[:3, 3:], Ia[3:, 3:]
    P = sp.Matrix([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    A2, B2, C2 = R * A * R.T, R * B * R.T, R * C * R.T
    Q, W = P * A2, P * B2
    top, low = B2 + Q.T, C2 + W + W.T + P * Q.T
    out = []
    for r in range(6):
        for c in range(r, 6):
            if r < 3 and c < 3:
                out.append(A2[r, c])
            elif r < 3:
                out.append(top[r, c - 3])
            else:
                out.append(low[r - 3, c - 3])
    subs, reduced = sp.cse(out, symbols=sp.numbered_symbols("x"), optimizations="basic")
    for name, expr in subs:
        print(f"    {name} = {sp.pycode(expr)}")
    for k, expr in enumerate(reduced):
        print(f"    out[k, {k}] += {sp.pycode(expr)}")


if __name__ == "__main__":
    main()
