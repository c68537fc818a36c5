"""One module per command of the ``certify`` command line."""
