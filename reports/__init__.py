"""What a person reads: tables, figures, the HTML report and the ``carene`` command line.

Nothing imports this package.
"""
