"""Paper experiments: functions from a config to results, figures and a report."""
