"""Campaign: sweeps of runs: the campaign model, the folder's state on disk, the executors
(local, Parsl), cost estimates, results tables, the report and the paper comparison.
"""
