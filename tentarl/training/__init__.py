"""PPO training of the seven variants: configs, curriculum, logs, checkpoints, the loop.

Examples:
    >>> from tentarl.training import load_config
    >>> load_config(["recipe=laser_1dcnn_fc"]).model.kind
    'conv1d'
"""

from tentarl.training.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint
from tentarl.training.config import (
    CurriculumConfig,
    PPOConfig,
    TrainConfig,
    check_compatible,
    compose_config,
    list_recipes,
    load_config,
)
from tentarl.training.curriculum import Curriculum
from tentarl.training.logging import LOGGERS, ProgressBar, RunLogger, check_logger
from tentarl.training.ppo import PPOTrainer, TrainingInterrupted, make_training_env, train
from tentarl.training.stats import episode_stats

__all__ = [
    "CHECKPOINT_NAME",
    "save_checkpoint",
    "load_checkpoint",
    "PPOConfig",
    "CurriculumConfig",
    "TrainConfig",
    "check_compatible",
    "compose_config",
    "list_recipes",
    "load_config",
    "Curriculum",
    "RunLogger",
    "ProgressBar",
    "LOGGERS",
    "check_logger",
    "PPOTrainer",
    "TrainingInterrupted",
    "episode_stats",
    "make_training_env",
    "train",
]
