"""chase: CasADi optimal control for fixed-wing UAVs that track and intercept evasive targets."""
__version__ = "0.2.0"
