"""`python -m zoo.train`: the entry point in `zoo.cli.train`."""
from zoo.cli.train import main

if __name__ == "__main__":
    main()
