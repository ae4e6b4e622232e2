"""`python -m zoo.bench`: the entry point in `zoo.cli.bench`."""
from zoo.cli.bench import main

if __name__ == "__main__":
    main()
