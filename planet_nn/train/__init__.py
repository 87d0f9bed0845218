"""The plain training loop, checkpoints and distributed set-up."""
