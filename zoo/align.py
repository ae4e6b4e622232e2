"""`python -m zoo.align`: the entry point in `zoo.cli.align`."""
from zoo.cli.align import main

if __name__ == "__main__":
    main()
