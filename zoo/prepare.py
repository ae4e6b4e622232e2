"""`python -m zoo.prepare`: the entry point in `zoo.cli.prepare`."""
from zoo.cli.prepare import main

if __name__ == "__main__":
    main()
