from cgx.cli import main

main()
