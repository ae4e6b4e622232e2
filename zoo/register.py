"""`python -m zoo.register`: the entry point in `zoo.cli.register`."""
from zoo.cli.register import main

if __name__ == "__main__":
    main()
