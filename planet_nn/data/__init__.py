"""Datasets: shard generation with a manifest, pair samplers and torch datasets."""
