"""The ``quadbench`` command line: parses options, calls pyquad, prints."""
