"""Campaigns: a grid of drives (grid), how they are run (executors: in process, a local
process pool, a Dask cluster), the index of a campaign's output folder (index) and the
whole (runner): resumable, one run folder and one campaign.csv row per item key."""
