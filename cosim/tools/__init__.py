"""Other FMI tools and hosts: the SSP in libcosim and ECOS compared with the master (:mod:`.libcosim_ecos`),
the FMI cross-check material (:mod:`.cross_check`), and the environment a plain C host needs
(:mod:`.host_environment`)."""
