"""The dashboard's screens: training, replay, and the small dialogs."""
