"""The reference backend on Brian2 (``pip install -e ".[reference]"``): :mod:`.backend` builds the network from
Brian2's objects, :mod:`.neurons` holds each neuron model's statements. Nothing here imports Brian2 but
:mod:`.backend`."""
