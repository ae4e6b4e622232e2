"""`python -m zoo.pretrained`: the entry point in `zoo.cli.pretrained`."""
from zoo.cli.pretrained import main

if __name__ == "__main__":
    main()
