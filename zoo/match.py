"""`python -m zoo.match`: the entry point in `zoo.cli.match`."""
from zoo.cli.match import main

if __name__ == "__main__":
    main()
