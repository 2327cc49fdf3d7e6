"""Analysis: free-surface profiles, error measures (RMSE, MPE) and analytical references."""
