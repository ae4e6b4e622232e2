"""The `python -m zoo.<name>` entry points (thin modules in `zoo/` run these), and what they share (`app`)."""
