# mk/campaign.mk: `make campaign`, a Monte Carlo dispersion campaign (not part of `make test`;
# its tests are tools/tests/test_campaign.py). tools/sbms_tools/campaign.py, tools/campaigns/.
#
#   make campaign                          the example spec: the paper's scenario, +-10 % link
#                                          mass, 1e-4 rad encoder noise, 1000 runs
#   make campaign CAMPAIGN_RUNS=100 CAMPAIGN_WORKERS=2 CAMPAIGN_SPEC=FILE CAMPAIGN_OUT=DIR
#   make campaign CAMPAIGN_ARGS='--scheduler tcp://HOST:PORT'   on an existing Dask cluster
#
# Results: $(CAMPAIGN_OUT)/results.parquet, campaign.md, campaign.html and the PNGs; started
# again with the same CAMPAIGN_OUT it skips the runs already there.

CAMPAIGN_SPEC    ?= tools/campaigns/paper_mass_noise.json
CAMPAIGN_OUT     ?= runs/campaign-$(basename $(notdir $(CAMPAIGN_SPEC)))
CAMPAIGN_RUNS    ?=
CAMPAIGN_WORKERS ?=
CAMPAIGN_ARGS    ?=

.PHONY: campaign
campaign: deps $(SBMS_SIL)
	$(Q)SBMS_BIN_DIR=$(abspath $(BIN)) PYTHONPATH=tools $(PYTHON) -m sbms_tools.campaign \
	    '$(CAMPAIGN_SPEC)' --out '$(CAMPAIGN_OUT)' \
	    $(if $(CAMPAIGN_RUNS),--runs '$(CAMPAIGN_RUNS)') \
	    $(if $(CAMPAIGN_WORKERS),--workers '$(CAMPAIGN_WORKERS)') $(CAMPAIGN_ARGS)
