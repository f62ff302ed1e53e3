"""Air-suction metering: the air-flow law and the suction plate's parameters
(:mod:`.airflow`), and the metering run that scores holes (:mod:`.metering_run`)."""
