"""`python -m zoo.export`: the entry point in `zoo.cli.export`."""
from zoo.cli.export import main

if __name__ == "__main__":
    main()
