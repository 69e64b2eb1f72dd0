"""Studies: scripts that answer one question each and print (or write) the figures behind a
section of docs/ (speed measurements live in benchmarks/)."""
