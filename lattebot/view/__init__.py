"""The browser replay of a finished brew (``lattebot view DIR``): :mod:`.replay` reads the folder,
:mod:`.scene` builds the 3-D scene in viser, :mod:`.player` the timeline, events and plots,
:mod:`.command` the server and the command line."""
