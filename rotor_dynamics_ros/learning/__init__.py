"""Learning from cuts (ROS-free): each cut's outcome (outcomes.py) updates a posterior over what the tap
test cannot see, the bearings, joints and today's cutting coefficients (posterior.py: importance weights
over particles whose SD limits are the likelihood's boundary), and the planner proposes the next test
cut (planner.py). docs/learning.md has the method and its measured accuracy."""
from .outcomes import OUTCOME_SOURCES, CutOutcome, parse_outcome
from .posterior import CutPosterior, LearningPrior, ParticleModels, PosteriorBoundary, cut_posterior
from .planner import PLANNER_GOALS, NextCut, next_cut

__all__ = ["CutOutcome", "CutPosterior", "LearningPrior", "NextCut", "OUTCOME_SOURCES", "PLANNER_GOALS",
           "ParticleModels", "PosteriorBoundary", "cut_posterior", "next_cut", "parse_outcome"]
