"""Vehicle identification: fit hover thrust, thrust lag, attitude response and link delay from
one short flight (or an existing log), and write the mission's vehicle section and gains.

``fit`` holds the pure fits; ``excite`` the excitation added to the controller's command;
``flight`` the identification flight; ``report`` the output; ``cli`` the command.
"""
