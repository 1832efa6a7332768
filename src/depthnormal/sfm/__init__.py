"""The paper's training pipeline: models, data, training, evaluation, command line."""
