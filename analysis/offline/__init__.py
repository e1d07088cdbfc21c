"""The paper's offline experiments on RoboTasks9-style data: regression (Table I),
linearity (Fig. 4) and simulated teleoperation (Fig. 5)."""
