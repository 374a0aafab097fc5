"""The quadrotor system description (SystemStructure.ssd and parameters/*.ssv), installed with
quav-ftc as ``quav_ftc.ssp``: ``quav-ftc build`` packs these files into the .ssp archive
(:func:`quav_ftc.system.quadrotor.system_files`); ``tools/ssp_generate.py`` regenerates them."""
