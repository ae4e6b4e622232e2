"""`python -m zoo.simulate`: the entry point in `zoo.cli.simulate`."""
from zoo.cli.simulate import main

if __name__ == "__main__":
    main()
