"""Running the hct command line in-process, for the CLI tests."""

from hct.cli import main


def run(capsys, *argv):
    """Run the CLI in-process; returns (exit status, stdout, stderr)."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err
