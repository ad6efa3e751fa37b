"""Epipolar geometry of linear cameras (Section 5): the matrices and estimators, then the robust relative pose.

Three modules, each importing only the ones before it (and the camera model below the package):
:mod:`cameras.epipolar.geometry` (6x6 fundamental and <=4x4 essential matrices, residuals, epipolar curves,
trilinear constraints, estimators from correspondences, RANSAC), :mod:`cameras.epipolar.refine` (cheirality,
Sampson least squares and the two-stage :func:`relative_pose` refinement) and :mod:`cameras.epipolar.relpose`
(the 6-match solver and the whole robust pipeline :func:`estimate_relative_pose`); beside them
:mod:`cameras.epipolar.stereo` (stereo-compatible pairs, rectification with linear cameras) and
:mod:`cameras.epipolar.quadric` (resampled rectification of quadric-family pairs). Everything public is
re-exported here, so ``from cameras.epipolar import fundamental_matrix, estimate_relative_pose`` works.
"""

from .geometry import (
    OMEGA,
    CalibratedEssentialModel,
    EssentialModel,
    EssentialSetup,
    EstimationFailure,
    FundamentalModel,
    algebraic_residuals,
    epipolar_conic,
    epipolar_curve,
    essential_matrix,
    fundamental_matrix,
    lift_matrix,
    plucker_primal,
    ransac,
    ray_distances,
    sampson_residuals,
    trilinear_residuals,
    trilinear_tensors,
)
from .quadric import QuadricRectification, rectify_quadrics
from .refine import (
    RelativePose,
    front_of_both,
    pose_covariance,
    refine_sampson,
    relative_pose,
    sampson_distances,
    sampson_leverage,
)
from .relpose import (
    DEFAULT_ROTATIONS,
    GeneralizedEpipolarModel,
    RelativePoseEstimate,
    estimate_relative_pose,
    solve_generalized_epipolar,
)
from .stereo import RectifiedPair, StereoCompatibility, rectify, stereo_compatible, stereo_partner

__all__ = [
    "CalibratedEssentialModel", "DEFAULT_ROTATIONS", "EssentialModel", "EssentialSetup", "EstimationFailure",
    "FundamentalModel", "GeneralizedEpipolarModel", "OMEGA", "RelativePose", "RelativePoseEstimate",
    "algebraic_residuals", "epipolar_conic", "epipolar_curve", "essential_matrix", "estimate_relative_pose",
    "fundamental_matrix", "front_of_both", "lift_matrix", "plucker_primal", "pose_covariance", "ransac",
    "ray_distances",
    "QuadricRectification", "RectifiedPair", "StereoCompatibility", "rectify", "rectify_quadrics",
    "stereo_compatible", "stereo_partner",
    "refine_sampson", "relative_pose", "sampson_distances", "sampson_leverage", "sampson_residuals",
    "solve_generalized_epipolar",
    "trilinear_residuals", "trilinear_tensors",
]
