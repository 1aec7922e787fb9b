"""Other simulators as plants: each module imports its simulator only when used
(``offboard_fxt.integrations.rotorpy``: ``pip install "offboard-fxt[rotorpy]"``)."""
