"""Synthetic Kinect v2 scenes with ground truth, kept apart from the correction core.

``generate(SCENES['paper'])`` yields ``SimFrame``s: the ``Frame`` the corrector consumes
(16UC1 depth, body index map, a Kinect-like tracker's skeletons) and its ``FrameTruth``.
``kinhand_ros.sim.bag`` writes scenes as rosbag2 MCAP bags with the truth beside them.
``kinhand_ros.sim.motion`` adds still people at a desk with keyframed arms (``desk_scene``);
``SceneConfig``'s model fields (tracker hand and INFERRED models, mixed flying pixels) feed
the model matrix of ``kinhand_ros.evaluation.matrix``.
"""

from kinhand_ros.sim.config import SCENES, SceneConfig
from kinhand_ros.sim.scene import BodyTruth, FrameTruth, HandTruth, SimFrame, generate

__all__ = ['SCENES', 'BodyTruth', 'FrameTruth', 'HandTruth', 'SceneConfig', 'SimFrame',
           'generate']
