# DDS Security on, its CA certificate missing
link:
  security:
    enabled: true
    identity_ca: nowhere/identity_ca.pem
