"""``ftcontrol explore``: an interactive explorer of gains, bounds and responses in the browser.

The logic is plain Python (`fields`, `state`, `evaluate`, `worker`); only `app`,
`plots` and `server` import Panel/Bokeh, which come with the optional extra
``pip install 'ftcontrol[explore]'``.
"""
