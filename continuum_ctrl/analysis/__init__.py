"""Analysis of the closed loop: spectrum, gains, LMI certificates, the paper's claims."""
