"""``python -m bench.docker``: the images and docker-compose.yml built and run (check.py)."""
