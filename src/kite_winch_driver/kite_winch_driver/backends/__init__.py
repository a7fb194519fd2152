"""Hardware backends of the winch driver, discovered through the kite_winch_driver.backends entry points."""
