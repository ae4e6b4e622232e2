"""`python -m zoo.eval`: the entry point in `zoo.cli.eval`."""
from zoo.cli.eval import main

if __name__ == "__main__":
    main()
