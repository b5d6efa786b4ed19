"""``python -m admissible_energy``: the ``admissible`` command line."""

if __name__ == "__main__":
    try:
        from admissible_energy.studies.cli import main
    except KeyboardInterrupt:
        # Ctrl-C while the command line loads, before it handles signals itself.
        import sys

        sys.stderr.write("admissible: interrupted; finished results are kept\n")
        raise SystemExit(130) from None
    raise SystemExit(main())
