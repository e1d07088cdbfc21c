"""The study server's services: the glue between the protocol rules, storage and live sessions."""
