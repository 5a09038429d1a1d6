"""The log-in page, throttled (accounts/throttle.py), and the user's choice of speed unit."""

from __future__ import annotations

import math
from typing import Any

from django import forms
from django.contrib.auth.forms import AuthenticationForm
from django.contrib.auth.views import LoginView
from django.http import HttpRequest, HttpResponse, HttpResponseBadRequest
from django.shortcuts import redirect
from django.urls import reverse
from django.utils.http import url_has_allowed_host_and_scheme
from django.views.decorators.http import require_POST

from accounts.selectors import signed_in_user
from accounts.services import speed_unit_set
from accounts.throttle import client_address, login_failure_record, login_success_record, wait_before_login


class ThrottledAuthenticationForm(AuthenticationForm):
    """Django's log-in form that refuses to try while its account or address is throttled."""

    def clean(self) -> dict[str, Any]:
        username = str(self.cleaned_data.get("username") or "")
        address = client_address(self.request)
        wait = wait_before_login(username=username, address=address)
        if wait is not None:
            minutes = max(1, math.ceil(wait.total_seconds() / 60))
            raise forms.ValidationError(
                f"Too many failed log-ins for this account or from this address. Try again in {minutes} "
                f"minute{'s' if minutes != 1 else ''}, or ask a colleague with admin rights to reset the password.",
                code="throttled",
            )
        try:
            cleaned = super().clean()
        except forms.ValidationError:
            login_failure_record(username=username, address=address)
            raise
        login_success_record(username=username)
        return cleaned


class ThrottledLoginView(LoginView):
    form_class = ThrottledAuthenticationForm

    def form_invalid(self, form: AuthenticationForm) -> HttpResponse:
        response = super().form_invalid(form)
        if any(error.code == "throttled" for error in form.errors.as_data().get("__all__", [])):
            response.status_code = 429
        return response


@require_POST
def speed_unit_view(request: HttpRequest) -> HttpResponse:
    """Keep the unit the user reads speeds in, and go back to the page the form was on (``next``, same site)."""
    try:
        speed_unit_set(user=signed_in_user(request), unit=request.POST.get("speed_unit", ""))
    except ValueError as exc:
        return HttpResponseBadRequest(str(exc), content_type="text/plain; charset=utf-8")
    target = request.POST.get("next", "")
    if not url_has_allowed_host_and_scheme(target, {request.get_host()}, require_https=request.is_secure()):
        target = reverse("home")
    return redirect(target)
