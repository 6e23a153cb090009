"""Mutation check of the test suite: does it catch small physics bugs?

Each mutant is a one-line change to the package (an exact string replaced once) that
breaks the physics the way a real bug would: a missing 2 pi r weight, a dropped hoop
term, a wrong elastic constant, a configured parameter silently ignored, a sign flip.
For each mutant the script copies the repository's tracked files to a scratch
directory, applies the change, runs the test suite there (the copy's package comes
first on PYTHONPATH, and the CLI tests run `python -m rpim_par` from the copy) and
records which tests fail.  A mutant that no test catches is a hole in the suite.

Run by hand after `make setup` (a full table: about 2 minutes per mutant):

    .venv/bin/python benchmarks/mutation_check.py [--only ID ...] [--first | --maxfail N] [--out FILE]

--first stops each run at its first failing test (pytest -x), --maxfail N after N
(much faster than the full table, but lists only the first catching tests).  The table (Markdown) is printed and, with --out,
written to FILE as it grows.  The exit code is 1 if any mutant survives.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (id, file, exact text, replacement, what the bug is)
MUTANTS = [
    ("gauss-hoop", "rpim_par/core/kinematics.py",
     "b[:, self.hoop, 0::self.dim] = phi / r[:, None]", "b[:, self.hoop, 0::self.dim] = 0.0 * phi / r[:, None]",
     "Gauss-point strain operator without the hoop strain u_r / r"),
    ("smoothed-hoop", "rpim_par/core/strain_operators.py",
     "hoop = csf.phi / centres[:, 0:1]", "hoop = 0.0 * csf.phi / centres[:, 0:1]",
     "smoothed strain operator without the hoop strain"),
    ("gauss-ring-weight", "rpim_par/core/integration.py",
     "self.quad.weights[sl] * kin.ring_weight(x)", "self.quad.weights[sl] * 2.0 * np.pi",
     "Gauss weights without the radius of the ring (2 pi instead of 2 pi r)"),
    ("smoothed-ring-weight", "rpim_par/core/integration.py",
     "weights = self.cells.areas[ids] * disc.kin.ring_weight(self.cells.centres[ids])",
     "weights = self.cells.areas[ids] * (2.0 * np.pi if disc.kin.axisymmetric else 1.0)",
     "smoothing-cell weights without the radius of the ring"),
    ("load-ring-weight", "rpim_par/core/assembly.py",
     "w = quad.weights * disc.kin.ring_weight(quad.points)",
     "w = quad.weights * (2.0 * np.pi if disc.kin.axisymmetric else 1.0)",
     "traction loads without the radius of the ring"),
    ("volumetric-ring-weight", "rpim_par/core/strain_operators.py",
     "ring = kin.ring_weight(flat).reshape(wts.shape)", "ring = np.where(kin.axisymmetric, 2.0 * np.pi, 1.0)",
     "projected volumetric rows (boundary integral of u.n) without the radius"),
    ("plane-stress-shear", "rpim_par/core/materials.py",
     "[0.0, 0.0, 0.5 * (1.0 - nu)]", "[0.0, 0.0, (1.0 - nu)]",
     "plane-stress shear modulus doubled"),
    ("plane-strain-coupling", "rpim_par/core/materials.py",
     "[[1.0 - nu, nu, 0.0], [nu, 1.0 - nu, 0.0]", "[[1.0 - nu, 0.5 * nu, 0.0], [0.5 * nu, 1.0 - nu, 0.0]",
     "plane-strain Poisson coupling halved"),
    ("axi-hoop-coupling", "rpim_par/core/materials.py",
     "[b, b, a, 0.0], [0.0, 0.0, 0.0, 0.5 - nu]", "[0.5 * b, 0.5 * b, a, 0.0], [0.0, 0.0, 0.0, 0.5 - nu]",
     "axisymmetric hoop-stress coupling to e_rr, e_zz halved"),
    ("plane-strain-szz", "rpim_par/core/materials.py",
     "szz = self.nu * (stress[:, 0] + stress[:, 1])", "szz = 0.5 * (stress[:, 0] + stress[:, 1])",
     "recovered plane-strain sigma_zz with 0.5 for nu"),
    ("von-mises-shear", "rpim_par/core/materials.py",
     "return np.sqrt(0.5 * d + 3.0 * np.sum(stress[:, shear] ** 2, axis=1))",
     "return np.sqrt(0.5 * d + 6.0 * np.sum(stress[:, shear] ** 2, axis=1))",
     "von Mises stress with the shear counted twice"),
    ("recovered-shear", "rpim_par/core/kinematics.py",
     "eps[:, row] = du[:, a, c] + du[:, c, a]", "eps[:, row] = 0.5 * du[:, a, c] + du[:, c, a]",
     "recovered shear strain with half of du_x/dy"),
    ("recovered-hoop", "rpim_par/core/kinematics.py",
     "eps[:, self.hoop] = np.where(on_axis, du[:, 0, 0], ur / np.where(on_axis, 1.0, r))",
     "eps[:, self.hoop] = np.where(on_axis, du[:, 0, 0], 0.0 * ur)",
     "recovered (nodal) axisymmetric stress without the hoop strain"),
    ("mq-exponent-ignored", "rpim_par/core/rbf.py",
     'given = {"alpha_c": alpha_c, "q": q, "eta": eta}', 'given = {"alpha_c": alpha_c, "q": None, "eta": eta}',
     "the configured multiquadric exponent q is silently ignored"),
    ("mq-derivative", "rpim_par/core/rbf.py",
     "return value, self.q * value / base", "return value, value / base",
     "multiquadric derivative without the factor q"),
    ("gaussian-shape-ignored", "rpim_par/driver.py",
     "basis = make_basis(rp.basis, alpha_c=rp.alpha_c, q=rp.q, eta=rp.eta)",
     'basis = make_basis(rp.basis, alpha_c=None if rp.basis == "gaussian" else rp.alpha_c, q=rp.q, eta=rp.eta)',
     "the configured Gaussian shape parameter is silently ignored"),
    ("tps-eta-ignored", "rpim_par/io/case.py",
     "return RpimSpec(basis, alpha_c, q, eta, poly, support, n_support, alpha_s)",
     "return RpimSpec(basis, alpha_c, q, 4.001, poly, support, n_support, alpha_s)",
     "the configured thin-plate-spline exponent is silently ignored"),
    ("tps-exponent", "rpim_par/core/rbf.py",
     "half = 0.5 * self.eta", "half = 0.5 * (self.eta - 1.0)",
     "thin-plate spline with the wrong exponent"),
    ("shape-gradient-sign", "rpim_par/core/shape.py",
     "rhs[:, :n, 1:] = -2.0 * r_der[..., None] * xi", "rhs[:, :n, 1:] = 2.0 * r_der[..., None] * xi",
     "radial part of the shape-function gradients with the wrong sign"),
    ("dc-eq7", "rpim_par/core/support.py",
     "return np.sqrt(np.pi) * radius / (np.sqrt(count) - 1.0)", "return radius / (np.sqrt(count) - 1.0)",
     "d_c of Eq. (7) without sqrt(pi) (support area r^2 instead of pi r^2)"),
    ("alpha-s-ignored", "rpim_par/core/support.py",
     "r_s = alpha_s * spacing", "r_s = 2.5 * spacing",
     "the configured support size alpha_s is silently ignored"),
    ("quadratic-term", "rpim_par/core/polynomial.py",
     "cols += [x * x, x * y, y * y]", "cols += [x * x, x * y, y * y * y]",
     "quadratic polynomial basis with y^3 for y^2"),
    ("gauss-points", "rpim_par/core/quadrature.py",
     "pts = (mid[:, None] + half[:, None] * xg[None, :]).ravel()",
     "pts = (mid[:, None] + 0.5 * half[:, None] * xg[None, :]).ravel()",
     "background-cell Gauss points pulled halfway toward the cell centres"),
    ("edge-normal", "rpim_par/core/strain_operators.py",
     "        put(row, c, a)\n", "        put(row, c, c)\n",
     "smoothed shear strain with the wrong normal component in du_y/dx"),
    ("point-bulk-halved", "rpim_par/core/volumetric.py",
     "k_cells = kappa - min(0.5 * kappa, point_bulk * mu)", "k_cells = kappa - min(0.5 * kappa, 0.5 * point_bulk * mu)",
     "projected formulation keeps half the configured point bulk modulus"),
    ("axi-volumetric-identity", "rpim_par/core/kinematics.py",
     "            m[self.hoop] = 1.0", "            m[self.hoop] = 0.0",
     "axisymmetric volumetric strain without the hoop strain"),
    ("bulk-modulus", "rpim_par/core/volumetric.py",
     "kappa = E / (3.0 * (1.0 - 2.0 * nu))", "kappa = E / (2.0 * (1.0 - 2.0 * nu))",
     "bulk modulus of the volumetric split with 2 for 3"),
    ("mixed-pressure-block", "rpim_par/parallel/mixed.py",
     "np.concatenate([b.data, -weights / kappa])",
     "np.concatenate([b.data, -2.0 * weights / kappa])",
     "mixed u-p system with the pressure block doubled (not the condensed form any more)"),
    ("mixed-pressure-recovery", "rpim_par/parallel/systems.py",
     "return -(vol.kappa / self.k2) * q_local", "return -(vol.kappa_cells / self.k2) * q_local",
     "cell pressure of the mixed solve recovered with the wrong modulus"),
    ("projected-szz", "rpim_par/core/volumetric.py",
     "szz = -pressure - 2.0 * law.shear_modulus / 3.0 * (strain[:, 0] + strain[:, 1])",
     "szz = -pressure + 2.0 * law.shear_modulus / 3.0 * (strain[:, 0] + strain[:, 1])",
     "projected plane-strain sigma_zz with the deviatoric part's sign flipped"),
    ("reaction-sign", "rpim_par/parallel/systems.py",
     "out = r.getArray() - f_owned[self.constrained - self.lo]",
     "out = r.getArray() + f_owned[self.constrained - self.lo]",
     "reactions K u + f instead of K u - f"),
    ("exact-shear-traction", "rpim_par/core/kinematics.py",
     "            t[:, a, c] = t[:, c, a] = voigt[:, row]", "            t[:, a, c] = voigt[:, row]",
     "exact traction sigma n without the shear part of t_y"),
    ("prescribed-value", "rpim_par/problem.py",
     "comps = [(c, np.full(ids.size, v)) for c, v in bc.components]",
     "comps = [(c, np.full(ids.size, 0.9 * v)) for c, v in bc.components]",
     "prescribed displacement values scaled by 0.9"),
    ("mirror-ur", "rpim_par/io/output.py",
     "disp = disp * np.array([-1.0, 1.0])", "disp = disp * np.array([1.0, 1.0])",
     "mirrored VTK half without u_r -> -u_r"),
    ("edge-gauss-points", "rpim_par/core/smoothing.py",
     "t = 0.5 * (1.0 + xg)", "t = 0.5 * (1.0 + 0.5 * xg)",
     "edge Gauss points of the smoothing cells pulled toward the segment midpoints"),
    ("subcells-ignored", "rpim_par/rank_integration.py",
     "return leaves(case.geometry, qs.cells, qs.subcells, roots=roots)",
     "return leaves(case.geometry, qs.cells, 2, roots=roots)",
     "the configured number of smoothing sub-cells is silently ignored"),
    ("gauss-order-ignored", "rpim_par/rank_integration.py",
     "GaussIntegration(cell_quadrature(case.geometry, qs.cells, qs.order)",
     "GaussIntegration(cell_quadrature(case.geometry, qs.cells, 4)",
     "the configured Gauss order is silently ignored"),
    ("volumetric-refine-ignored", "rpim_par/rank_integration.py",
     "coarse = smoothing_cells(case, pts, tree, fs.refine_to, roots)",
     "coarse = smoothing_cells(case, pts, tree, 2.0 * fs.refine_to, roots)",
     "quadtree volumetric cells refined to twice the configured size"),
    ("partition-owner", "rpim_par/rank_integration.py",
     "return curve.owner_of_points(group_centres)[groups]", "return curve.owner_of_points(points)",
     "volumetric groups split across ranks (each rank averages only its part of a cell)"),
    ("finite-hoop-stretch", "rpim_par/core/kinematics.py",
     "            F[:, i, j] += h[:, row]\n",
     "            F[:, i, j] += h[:, row] * (0.5 if (i, j) == (2, 2) else 1.0)\n",
     "finite-strain F with half the axisymmetric hoop stretch u_r / R"),
    ("finite-tangent-pressure", "rpim_par/core/hyperelastic.py",
     "+ p[:, None, None, None, None] * d2J", "+ 0.0 * p[:, None, None, None, None] * d2J",
     "neo-Hookean tangent without the pressure's d2J/dF2 term (no longer the derivative of P)"),
    ("halo-no-reach", "rpim_par/parallel/halo.py",
     "        box = (targets.min(axis=0) - reach, targets.max(axis=0) + reach)\n",
     "        box = (targets.min(axis=0), targets.max(axis=0))\n",
     "halo exchange without the reach: a node near a rank boundary misses its nearest cells"),
    ("pressure-ties-dropped", "rpim_par/core/volumetric.py",
     "    w = np.where(dist <= kth, w, 0.0)\n",
     "    w = np.where(np.arange(dist.shape[1]) < k, w, 0.0)\n",
     "nodal pressure from the first k cells only: which of the tied cells enter depends on the tree"),
    ("loads-kept-at-home", "rpim_par/problem.py",
     "    mine, received = linalg.entries_to_owners(dofs, values, np.asarray(dof_ranges))\n",
     "    inside = (dofs >= lo) & (dofs < hi)\n    mine, received = dofs[inside], values[inside]\n",
     "a rank's load entries on another rank's rows dropped instead of sent to their owner"),
    ("support-reach-no-lipschitz", "rpim_par/core/support.py",
     "    reach = d[:, k_min - 1] + a\n",
     "    reach = d[:, k_min - 1] - a\n",
     "a rank's support nodes from the k-th distance at the block centres only: points away from them lose nodes"),
    ("ties-by-tree", "rpim_par/core/support.py",
     "        order = np.lexsort((tie_order(tree.data[i]) if keys is None else keys[i], d), axis=1)[:, :k]\n",
     "        order = np.lexsort((np.arange(d.shape[1])[None, :] + 0 * i, d), axis=1)[:, :k]\n",
     "ties at the k-th node broken by the tree's own order, as cKDTree does"),
    ("kernel-ties-by-tree", "rpim_par/core/support_kernel.py",
     "while m > 0 and (d[m - 1] > dj or (d[m - 1] == dj and key[m - 1] > kj)):",
     "while m > 0 and d[m - 1] > dj:",
     "the compiled selection breaks ties by the tree's own order"),
    ("grid-stops-a-ring-early", "rpim_par/core/grid_kernel.py",
     "if gap > near_d[k - 1] + EDGE_SLACK * cell:",
     "if gap + cell > near_d[k - 1] + EDGE_SLACK * cell:",
     "the bucket grid stops one ring before every node at the k-th distance is seen"),
    ("grid-ties-by-scan", "rpim_par/core/grid_kernel.py",
     "while m > 0 and (near_d[m - 1] > d or (near_d[m - 1] == d and near_key[m - 1] > key)):",
     "while m > 0 and near_d[m - 1] > d:",
     "the bucket grid breaks ties at the k-th distance by its scan order"),
    ("near-tie-not-requeried", "rpim_par/core/support.py",
     "open_tie = np.flatnonzero(dist[:, kq - 1] <= dist[:, k - 1] * (1.0 + NEAR_TIE))",
     "open_tie = np.flatnonzero(dist[:, kq - 1] == dist[:, k - 1])",
     "a node the tree leaves out a few ulps before its last one is not looked for"),
]


def tracked_files():
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [f for f in out.splitlines() if f]


def make_copy(dest):
    for rel in tracked_files():
        src = os.path.join(ROOT, rel)
        if os.path.isfile(src):
            os.makedirs(os.path.dirname(os.path.join(dest, rel)) or dest, exist_ok=True)
            shutil.copy2(src, os.path.join(dest, rel))


def apply(copy, rel, old, new):
    path = os.path.join(copy, rel)
    with open(path) as f:
        text = f.read()
    count = text.count(old)
    if count != 1:
        raise SystemExit(f"mutant text occurs {count} times in {rel} (must be exactly once): {old!r}")
    with open(path, "w") as f:
        f.write(text.replace(old, new))


def run_suite(copy, maxfail, timeout):
    """(failing test ids, seconds, note) of pytest in `copy`, after building the copy's
    kernels ahead of time as `make setup` does (they are not tracked files; the suite
    requires them, and a kernel mutant must reach them)."""
    env = dict(os.environ, PYTHONPATH=copy, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    build = subprocess.run([sys.executable, "-m", "rpim_par.core.aot_kernels"], cwd=copy, env=env,
                           capture_output=True, text=True)
    if build.returncode:
        return [], 0.0, "kernels not built ahead of time: " + build.stderr.strip().splitlines()[-1]
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--tb=no", "-rfE", "tests"]
    if maxfail:
        cmd.insert(4, f"--maxfail={maxfail}")
    t0 = time.time()
    try:
        proc = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return [], time.time() - t0, "timeout"
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    note = "" if failed or proc.returncode == 0 else f"pytest exit {proc.returncode}"
    return failed, time.time() - t0, note


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="mutant ids to run (default: all)")
    ap.add_argument("--first", action="store_true", help="stop each suite run at its first failure")
    ap.add_argument("--maxfail", type=int, default=0, help="stop each suite run after this many failures")
    ap.add_argument("--out", help="write the Markdown table to this file as it grows")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per suite run (900)")
    ap.add_argument("--list", action="store_true", help="list the mutants (and check their text) and exit")
    args = ap.parse_args()
    mutants = [m for m in MUTANTS if not args.only or m[0] in args.only]
    if args.list:
        for mid, rel, old, _, what in mutants:
            with open(os.path.join(ROOT, rel)) as f:
                found = f.read().count(old)
            print(f"{mid:28s} {rel:34s} {'ok' if found == 1 else f'TEXT FOUND {found} TIMES'}  {what}")
        return 0
    lines = ["| mutant | bug | failing tests |", "| --- | --- | --- |"]
    survivors = []
    with tempfile.TemporaryDirectory(prefix="rpim_mutants_") as scratch:
        base = os.path.join(scratch, "_base")  # one snapshot: later edits of the tree do not leak in
        make_copy(base)
        for mid, rel, old, new, what in mutants:
            copy = os.path.join(scratch, mid)
            shutil.copytree(base, copy)
            apply(copy, rel, old, new)
            failed, seconds, note = run_suite(copy, 1 if args.first else args.maxfail, args.timeout)
            shutil.rmtree(copy, ignore_errors=True)
            names = sorted({f.split("::", 1)[-1].split("[")[0] for f in failed})
            if not failed:
                survivors.append(mid)
            caught = (f"{len(failed)}: " + ", ".join(names)) if failed else f"**none** {note}".strip()
            lines.append(f"| `{mid}` | {what} | {caught} |")
            print(f"[{seconds:6.1f} s] {mid}: {caught}", flush=True)
            if args.out:
                with open(args.out, "w") as f:
                    f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"\n{len(mutants) - len(survivors)} of {len(mutants)} mutants caught"
          + (f"; survivors: {', '.join(survivors)}" if survivors else ""))
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
