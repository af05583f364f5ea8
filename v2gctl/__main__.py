from v2gctl.cli import main

main()
