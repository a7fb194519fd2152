"""The kite command line and the tools around the runtime graph: bring-up (kite up), the headless batch
runner (kite sim), replay, report and identify. Nothing here runs on the winch computer's control path."""
