"""lincam's geometry core: linear cameras in pure NumPy (no Mitsuba import here)."""

from .admissible import (
                         AmbiguityLocus,
                         Classification,
                         ClassificationND,
                         MinimalPolynomial,
                         classify,
                         classify_nd,
                         conditioning_frame,
                         minimal_polynomial,
)
from .camera import CAMERA_TYPES, LinearCamera
from .camfile import camera_from_dict, load_camera, save_camera
from .congruence import LinearCongruence, glc_congruence, glc_rays
from .constructors import (
                         VIEW_KINDS,
                         from_glc,
                         from_lines,
                         from_map,
                         from_perspective,
                         look_at,
                         look_at_retina,
                         oblique,
                         orthographic,
                         pencil,
                         pinhole,
                         pushbroom,
                         two_slit,
                         x_fov,
)
from .epipolar import (
                         EssentialModel,
                         EssentialSetup,
                         EstimationFailure,
                         FundamentalModel,
                         RelativePose,
                         RelativePoseEstimate,
                         essential_matrix,
                         estimate_relative_pose,
                         fundamental_matrix,
                         ransac,
                         relative_pose,
)
from .errors import CameraError, CameraFileError, IllConditionedWarning, NotAdmissibleError
from .lines import (
                         homogeneous,
                         is_line,
                         join,
                         line_distance,
                         line_from_point_direction,
                         line_map,
                         meet_plane,
                         meets,
                         plucker_quadric,
                         point_on_line,
                         reciprocal_product,
                         star,
)
from .projection import direct_projection, inverse_projection, inverse_projection_matrix, lift
from .standard import standard_lift, standard_lines, standard_map, standard_project

__all__ = [
    "AmbiguityLocus", "CAMERA_TYPES", "CameraError", "CameraFileError", "Classification", "ClassificationND",
    "EssentialModel", "EssentialSetup", "EstimationFailure", "FundamentalModel", "LinearCamera", "LinearCongruence",
    "RelativePoseEstimate", "estimate_relative_pose",
    "MinimalPolynomial", "NotAdmissibleError", "RelativePose", "VIEW_KINDS", "camera_from_dict", "classify",
    "classify_nd", "conditioning_frame",
    "IllConditionedWarning", "direct_projection", "essential_matrix", "from_glc", "from_lines", "from_map",
    "from_perspective",
    "fundamental_matrix", "glc_congruence", "glc_rays", "homogeneous", "inverse_projection",
    "inverse_projection_matrix", "is_line", "join", "lift", "line_distance", "line_from_point_direction", "line_map",
    "load_camera", "look_at", "look_at_retina", "meet_plane", "meets", "minimal_polynomial", "oblique",
    "orthographic", "pencil", "pinhole", "plucker_quadric", "point_on_line", "pushbroom", "ransac",
    "reciprocal_product", "relative_pose", "save_camera", "standard_lift", "standard_lines", "standard_map",
    "standard_project", "star", "two_slit", "x_fov",
]
__version__ = "0.1.0"
