"""The closed loop of paper Fig. 3: `simulate`, the actuator path (`actuators`), the sensors, fault
injection (`faults`), the production baseline (`rsc`) and the run's result (`result`)."""
