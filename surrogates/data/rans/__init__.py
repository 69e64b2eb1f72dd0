"""OpenFOAM RANS ground truth: the hull as an STL, one simpleFoam case per (speed, angle)
condition, cell values averaged into the planning voxels, and the dataset file built from them.

Modules: ``hull_stl`` (surface), ``case`` (case folder from the template), ``solver`` (runs the
OpenFOAM steps, checks mesh and convergence), ``sampling`` (cells -> voxels), ``build``
(conditions, shards, resume), ``dataset`` (the file of the converged conditions), ``card`` (its
data card). docs/rans.md describes the case and the checks.
"""
