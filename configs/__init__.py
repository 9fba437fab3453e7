"""tentarl's hydra configs, shipped as the package ``tentarl.configs`` (see setup.py)."""
