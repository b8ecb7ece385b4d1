"""Robot adapters (hardware, beside the store adapters): stream a timed trajectory to a KUKA
controller over RSI, or to an in-process simulator. Chosen by configuration."""
